"""Test helper: run the README's ``ros2 run`` lines the way ``ros2 run`` starts them.

``ros2 run PKG EXE ARGS`` executes ``<prefix>/lib/PKG/EXE ARGS``; here the prefix is the
workspace's ``install/PKG``. The lines are taken verbatim from the README's ROS block and
started in the README's order, each once the previous one is up (recorder: bag created;
controller: the recorder matched to its publishers), in a leased ROS domain. Paths in the
lines are relative to the repository root: the processes run in ``workdir``, which links the
repository's ``config/`` and ``crane_leveling/`` so that the bag (``out/bag``) lands there.

Usable as a script to measure a checkout: ``python test/readme_path.py REPO WORKDIR``.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]


def readme_ros_lines(repo: Path) -> list[list[str]]:
    """The ``ros2 run`` command lines of the README (argv lists, in order)."""
    text = (repo / "README.md").read_text(encoding="utf-8")
    lines = re.findall(r"^ros2 run .*$", text, flags=re.MULTILINE)
    return [shlex.split(line) for line in lines]


def installed_argv(repo: Path, argv: list[str]) -> list[str]:
    """``ros2 run PKG EXE ARGS`` -> ``install/PKG/lib/PKG/EXE ARGS``."""
    assert argv[:2] == ["ros2", "run"], argv
    pkg, exe, *rest = argv[2:]
    return [str(repo / "install" / pkg / "lib" / pkg / exe), *rest]


def _wait(condition, procs, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        for name, proc, log in procs:
            if proc.poll() is not None:
                raise RuntimeError(
                    f"{name} exited ({proc.returncode}) {what}: "
                    f"{log.read_text(errors='replace')[-600:]}"
                )
        if time.monotonic() > deadline:
            raise RuntimeError(f"timeout: {what}")
        time.sleep(0.05)


def run_readme_path(
    repo: Path, workdir: Path, domain: int, timeout: float = 900.0, order: tuple[str, ...] = ()
) -> Path:
    """Run the README's lines in ``workdir``; returns the bag directory written.

    ``order``: executable names to start in this order instead of the README's (measuring an
    old README whose order loses the start of the run)."""
    from crane_sim.nodes.graph import node_env, stop

    workdir.mkdir(parents=True, exist_ok=True)
    for name in ("config", "crane_leveling"):
        link = workdir / name
        if not link.exists():
            link.symlink_to(repo / name)
    env = node_env(domain)
    procs: list[tuple[str, subprocess.Popen, Path]] = []
    bag = None
    try:
        lines = readme_ros_lines(repo)
        if order:
            lines.sort(key=lambda argv: order.index(argv[3]))
        for argv in lines:
            exe = argv[3]
            log = workdir / f"{exe}.log"
            with open(log, "w") as handle:
                proc = subprocess.Popen(
                    installed_argv(repo, argv),
                    cwd=workdir,
                    env=env,
                    stdout=handle,
                    stderr=subprocess.STDOUT,
                    stdin=subprocess.DEVNULL,
                )
            procs.append((exe, proc, log))
            if exe == "recorder":
                output = next(a.split(":=", 1)[1] for a in argv if a.startswith("output:="))
                bag = workdir / output
                _wait(bag.exists, procs, 60.0, "recorder did not create its bag")
            elif exe == "controller" and any(p[0] == "recorder" for p in procs):
                rec_log = next(p[2] for p in procs if p[0] == "recorder")

                def matched(log: Path = rec_log) -> bool:
                    return log.read_text(errors="replace").count("publishers=1") >= 2

                _wait(matched, procs, 60.0, "recorder not matched to the controller")
        plant = next(p for p in procs if p[0] == "plant")[1]
        plant.wait(timeout)
        if plant.returncode != 0:
            raise RuntimeError(f"plant exited with {plant.returncode}")
    finally:
        for name, proc, _ in procs:
            if name != "recorder":
                stop(proc)
        for name, proc, _ in procs:
            if name == "recorder":
                stop(proc)
    assert bag is not None and (bag / "metadata.yaml").is_file(), "the recorder closed no bag"
    return bag


if __name__ == "__main__":
    import math

    repo_arg, work_arg = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    sys.path[:0] = [str(repo_arg / "crane_sim"), str(repo_arg / "crane_leveling")]
    from crane_sim.io.bag import read_messages
    from crane_sim.nodes.graph import DomainLease

    with DomainLease() as lease:
        out_bag = run_readme_path(
            repo_arg,
            work_arg,
            lease.domain,
            order=tuple(sys.argv[3].split(",")) if len(sys.argv) > 3 else (),
        )
    states = read_messages(out_bag, ["/crane/state"])["/crane/state"]
    peak = max(abs(msg.chassis_roll) for _, msg in states)
    print(f"{out_bag}: {len(states)} states, peak |chassis_roll| = {math.degrees(peak):.3f} deg")
