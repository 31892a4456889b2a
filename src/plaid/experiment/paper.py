"""The paper's published numbers, to print beside ours.

Berseth, Xie, Cernek and van de Panne, *Progressive Reinforcement Learning with Distillation for
Multi-Skilled Motion Control*, ICLR 2018:

- Table 2, "Final average reward for each method": the score (mean reward per step over 100 s
  episodes, in [0, 1]) of each method's final policy, after training on *gaps*, on each task.
- Table 1, "relative percentage changes in the average reward": (final - expert) / expert, where
  the expert is the policy produced at the end of training for the task in the column: 0 is no
  forgetting, -1 is forgetting the task completely, > 0 is getting better at it afterwards.

Both are keyed by our method names (``plaid``, ``tl-only``, ``tl-only-distill``,
``multitasker``); the paper gives no numbers for the Parallel baseline ("we were only able to
get fair results for the *flat* task"). Each row has the five tasks and their ``average``.
"""

from __future__ import annotations

from typing import Final

PAPER_CURRICULUM: Final[tuple[str, ...]] = ("flat", "incline", "steps", "slopes", "gaps")
"""The tasks of the paper's tables, in the order it learns them: its numbers are comparable
only with a curriculum over the same tasks in the same order."""

PAPER_LABELS: Final[dict[str, str]] = {
    "plaid": "PLAiD",
    "tl-only": "TL-Only",
    "tl-only-distill": "TL-Only (with Distill)",
    "multitasker": "MultiTasker",
}
"""The paper's name for each of our methods that its tables report."""

TABLE2_FINAL_SCORE: Final[dict[str, dict[str, float]]] = {
    "plaid": {"flat": 0.891, "incline": 0.800, "steps": 0.666, "slopes": 0.602, "gaps": 0.529,
              "average": 0.698},
    "tl-only": {"flat": 0.790, "incline": 0.662, "steps": 0.615, "slopes": 0.543, "gaps": 0.626,
                "average": 0.647},
    "tl-only-distill": {"flat": 0.903, "incline": 0.719, "steps": 0.781, "slopes": 0.671,
                        "gaps": 0.543, "average": 0.723},
    "multitasker": {"flat": 0.844, "incline": 0.757, "steps": 0.677, "slopes": 0.656,
                    "gaps": 0.504, "average": 0.688},
}
"""The paper's Table 2: the final policy's score on each task, and the average over tasks."""

TABLE1_RELATIVE_CHANGE: Final[dict[str, dict[str, float]]] = {
    "plaid": {"flat": 0.054, "incline": 0.155, "steps": 0.001, "slopes": 0.043, "gaps": -0.083,
              "average": 0.063},
    "tl-only": {"flat": -0.065, "incline": -0.044, "steps": -0.235, "slopes": -0.242,
                "gaps": 0.000, "average": -0.147},
    "tl-only-distill": {"flat": 0.068, "incline": 0.039, "steps": -0.030, "slopes": -0.062,
                        "gaps": -0.133, "average": -0.024},
    "multitasker": {"flat": -0.001, "incline": -0.053, "steps": -0.030, "slopes": 0.119,
                    "gaps": 0.000, "average": 0.009},
}
"""The paper's Table 1: (final - expert) / expert per task, and the average; negative is
forgotten."""
