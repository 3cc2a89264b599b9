<?xml version="1.0"?>
<!-- Lets package://handover_models/... URLs resolve to this folder with no network. -->
<package format="2">
  <name>handover_models</name>
  <version>0.1.0</version>
  <description>Robot, gripper, hand, object and scenario models of the handover project.</description>
  <maintainer email="handover@example.org">handover developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
