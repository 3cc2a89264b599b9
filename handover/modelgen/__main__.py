"""`python -m handover.modelgen`: regenerate the robot, gripper and receiver-hand models in models/."""

import argparse
from pathlib import Path

from handover.modelgen import gripper_2fg7, receiver_hand, ur5e
from handover.paths import models_dir


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=None, help="models folder (default: the repo's)")
    args = parser.parse_args()
    out = args.out or models_dir()
    for path in ur5e.write(out) + gripper_2fg7.write(out) + receiver_hand.write(out):
        print(path)


if __name__ == "__main__":
    main()
