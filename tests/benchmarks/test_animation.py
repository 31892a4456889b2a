"""benchmarks/animation.py: both GIF writers timed on the same frames, and their errors read back."""


def test_both_writers_write_the_same_frames(benchmark_script):
    bench = benchmark_script("animation")
    out = bench.measure("steps", seconds=0.4, width=96, repeats=1)
    assert out["frames"] == 10 and out["size"] == [96, 54]
    assert out["one_palette_s"] > 0 and out["palette_per_frame_s"] > 0 and out["speedup"] > 0
    for name in ("one_palette", "palette_per_frame"):
        assert out[f"{name}_bytes"] > 0
        assert 0 <= out[f"{name}_mean_error"] < 2.0  # a GIF of the side view is near-exact
        assert out[f"{name}_max_error"] <= 64
