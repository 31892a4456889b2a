"""plaid.provenance: the CPU, libraries and commit a result records, checked against what the
machine and git say themselves."""

import subprocess
from pathlib import Path

from plaid import provenance

ROOT = Path(__file__).resolve().parents[1]


def test_the_cpu_model_is_the_one_the_system_reports():
    cpuinfo = Path("/proc/cpuinfo")
    names = [line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines()
             if line.startswith("model name")] if cpuinfo.exists() else []
    assert provenance.cpu_model() == (names[0] if names else provenance.cpu_model())
    assert provenance.cpu_model()


def test_the_commit_of_a_checkout_and_whether_it_has_changes(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    (repo / "a.txt").write_text("one\n")
    subprocess.run(git + ["add", "a.txt"], check=True)
    subprocess.run(git + ["commit", "-qm", "one"], check=True)
    head = subprocess.run(git + ["rev-parse", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()
    assert provenance.source_commit(repo) == (head, False)
    (repo / "new.txt").write_text("untracked files are not a change of the code\n")
    assert provenance.source_commit(repo) == (head, False)
    (repo / "a.txt").write_text("two\n")
    assert provenance.source_commit(repo) == (head, True)
    assert provenance.source_commit(tmp_path) == (None, None)  # not a checkout


def test_machine_names_this_process_libraries():
    import mujoco
    import torch

    info = provenance.machine()
    assert info["torch"] == torch.__version__.split("+")[0] or info["torch"] == torch.__version__
    assert info["mujoco"] == mujoco.__version__ and info["cores"] >= 1
    if (ROOT / ".git").exists():  # the suite runs from a checkout
        commit, _ = provenance.source_commit(ROOT)
        assert info["commit"] == commit and len(commit) == 40
