"""The upper bounds of every size that a config, a flag or a checkpoint can ask plaid for.

A size is checked against its bound before anything is allocated, so that a typo (``num_envs:
100000000``) or a crafted checkpoint (``policy_spec.hidden: [1000000000]``) is one clear error
naming the bound, not minutes of work ending in a ``MemoryError``. The bounds are far above
what any of plaid's presets uses (docs/LIMITS.md lists them with the presets' values).

    check_at_most("num_envs", 100_000_000, MAX_NUM_ENVS)   # ValueError: ... at most 4096 ...
"""

from __future__ import annotations

MAX_SEED = 2**32 - 1
"""A seed is an integer in [0, 2**32 - 1] (NumPy's legacy seeds, and what every source takes)."""
MAX_NUM_ENVS = 4096
"""Parallel envs of one training run (the presets use 64; each env holds a MuJoCo model)."""
MAX_TOTAL_STEPS = 10**11
"""Env steps of one training run (the main job's longest stage is 3.3 M)."""
MAX_MINUTES = 1e6
"""Minutes of a training budget (``--minutes``), or that a stage's ``result.json`` may report:
about two years, more is not a measurement."""
MAX_SEEDS = 1000
"""Seeds of one experiment (the presets run 1 to 5)."""
MAX_EPISODES = MAX_NUM_ENVS
"""Episodes of one evaluation (``plaid eval --episodes``; the main job scores 30): they run at
once, one env each."""
MAX_EPISODE_SECONDS = 3600.0
"""Seconds of one evaluation or rendered episode (the paper's are 100 s)."""
MAX_RENDER_WIDTH = 3840
"""Width of an animation in pixels (the default is 480; the height is 9/16 of it)."""
MAX_RENDER_BYTES = 2 * 1024**3
"""Memory for one animation's frames, width x height x 3 bytes each (4 s at 480 px take 47
MB): ``plaid render`` holds the frames before it encodes them."""
MAX_HIDDEN_UNITS = 8192
"""Units of one hidden layer (the paper's nets have 512 and 256)."""
MAX_HIDDEN_LAYERS = 16
"""Hidden layers of one net (the paper's have 2)."""
MAX_NET_PARAMETERS = 50_000_000
"""Weights of one net (the paper's blind policy has about 160 thousand)."""
MAX_CONV_FILTERS = 1024
"""Filters or dense units of a sighted net's terrain branch (the defaults are 8 and 32); its
weights, the convolution as a matrix included, count in :data:`MAX_NET_PARAMETERS`."""


def check_at_most(name: str, value, bound, what: str = "") -> None:
    """``ValueError`` naming ``name`` and ``bound`` unless ``value <= bound``."""
    if value > bound:
        raise ValueError(f"{name} must be at most {bound:,}{what}, got {value:,}")


def check_net_size(name: str, hidden, inputs: int, outputs: int) -> None:
    """``ValueError`` naming ``name`` unless a net of ``hidden`` layers between ``inputs`` and
    ``outputs`` stays within :data:`MAX_HIDDEN_LAYERS`, :data:`MAX_HIDDEN_UNITS` and
    :data:`MAX_NET_PARAMETERS`."""
    sizes = [int(h) for h in hidden]
    check_at_most(f"{name} (its number of layers)", len(sizes), MAX_HIDDEN_LAYERS)
    for size in sizes:
        check_at_most(f"{name} (a layer's units)", size, MAX_HIDDEN_UNITS)
    widths = [int(inputs), *sizes, int(outputs)]
    weights = sum((a + 1) * b for a, b in zip(widths, widths[1:]))
    check_at_most(f"{name} (its weights)", weights, MAX_NET_PARAMETERS)


def check_sighted_size(name: str, char_dim: int, terrain_dim: int, hidden, conv_filters: int,
                       conv_width: int, terrain_dense: int, outputs: int) -> None:
    """``ValueError`` naming ``name`` unless a sighted net (``plaid.networks.nets.SightedNet``)
    of these sizes stays within :data:`MAX_CONV_FILTERS` and :data:`MAX_NET_PARAMETERS`,
    counting its terrain branch (the convolution as a ``terrain_dim x conv_filters x
    positions`` matrix, the dense layer after it) and the terrain features that every hidden
    layer reads beside its input."""
    check_at_most(f"{name} (conv_filters)", conv_filters, MAX_CONV_FILTERS)
    check_at_most(f"{name} (terrain_dense)", terrain_dense, MAX_CONV_FILTERS)
    if not 1 <= conv_width <= terrain_dim:
        raise ValueError(f"{name}: conv_width must be in [1, terrain_dim={terrain_dim}], got "
                         f"{conv_width}")
    conv_out = conv_filters * (terrain_dim - conv_width + 1)
    widths = [int(char_dim), *(int(h) for h in hidden)]
    weights = (terrain_dim * conv_out + (conv_out + 1) * terrain_dense
               + sum((a + terrain_dense + 1) * b for a, b in zip(widths, widths[1:]))
               + (widths[-1] + 1) * outputs)
    check_at_most(f"{name} (its weights, the terrain branch's included)", weights,
                  MAX_NET_PARAMETERS)


def check_animation(seconds: float, fps: float, width: int, height: int) -> None:
    """``ValueError`` unless an animation of ``seconds`` at ``fps`` and ``width`` x ``height``
    pixels fits :data:`MAX_RENDER_WIDTH`, :data:`MAX_EPISODE_SECONDS` and
    :data:`MAX_RENDER_BYTES`, checked before anything is simulated or drawn."""
    check_at_most("--width", width, MAX_RENDER_WIDTH)
    check_at_most("--seconds", seconds, MAX_EPISODE_SECONDS)
    frames = int(seconds * fps) + 1
    need = frames * int(width) * int(height) * 3
    if need > MAX_RENDER_BYTES:
        raise ValueError(f"--seconds {seconds:g} at --width {width} make {frames:,} frames of "
                         f"{need / 1024**3:.1f} GiB, over plaid's bound of "
                         f"{MAX_RENDER_BYTES / 1024**3:.0f} GiB for one animation; render fewer "
                         f"seconds or a narrower animation")
