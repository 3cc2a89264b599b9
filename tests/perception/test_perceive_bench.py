import json

from handover.bench.perceive import main, run_perception_benchmark


def test_benchmark_runs_and_reports(capsys):
    result = run_perception_benchmark(2, seed=5)
    assert result["trials"] == 2 and len(result["records"]) == 2
    for key in ("handedness_accuracy", "center_error_m", "direction_error_deg", "palm_normal_error_deg",
                "time_per_frame_s", "meets_targets"):
        assert key in result
    assert main(["--trials", "1", "--seed", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"] == 1 and out["records"][0]["found"]
