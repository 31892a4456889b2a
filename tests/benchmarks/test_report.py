"""benchmarks/_report.py: the parts' timer."""

import time


def test_timed_adds_each_calls_wall_clock_and_returns_its_result(benchmark_script):
    report = benchmark_script("_report")
    seconds = {"sleep": 0.5}
    nap = report.timed(seconds, "sleep", lambda s, tag="": (time.sleep(s), tag)[1])
    assert nap(0.02, tag="a") == "a" and nap(0.01) == ""
    assert 0.53 <= seconds["sleep"] < 0.6  # 0.5 it had, plus two calls of at least 0.02, 0.01
