"""What the experiments survive: SIGKILL at random moments (resume loses, duplicates and
corrupts nothing), worker processes killed mid-run (their units are redone), Ctrl-C (no orphan
workers), damaged files, and a long soak (memory, file handles, processes).

The long trials are ``slow``; each prints a JSON line with its figures (the README's
Reliability section quotes them): ``python -m pytest -m slow tests/test_reliability.py -s``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import ROOT, SCRIPTS

from planners.experiments import budget_sweep
from planners.experiments.parallel import run_units

TOURNAMENT = ["-K", "3", "-L", "2", "--runner-candidates", "3", "-T", "4", "--restarts", "4"]
SWEEP = ["--pairs", "4x2", "2x4", "-T", "4", "--restarts", "2", "--seed", "3"]


def _default_sigint() -> None:
    # pytest-xdist's workers ignore SIGINT, and an ignored signal stays ignored in children:
    # give the script the default handling a terminal would (Python's KeyboardInterrupt)
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _popen(script: str, *args: Any) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, str(SCRIPTS / script), *map(str, args)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group: kill it and its workers together
        preexec_fn=_default_sigint,
    )


def _run(script: str, *args: Any) -> None:
    p = _popen(script, *args)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-3000:]


def _children(pid: int) -> list[int]:
    """Every live descendant of ``pid`` (from /proc)."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                parent[int(d.name)] = int(fields[1])
    out, frontier = [], [pid]
    while frontier:
        p = frontier.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        frontier += kids
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _episodes(out: Path) -> dict[tuple[Any, ...], tuple[Any, ...]]:
    """episodes.jsonl as {key: outcome}; fails on a torn line or a duplicated key."""
    rows: dict[tuple[Any, ...], tuple[Any, ...]] = {}
    text = (out / "episodes.jsonl").read_text()
    assert text.endswith("\n")
    for line in text.splitlines():
        r = json.loads(line)
        key = (r["scenario"], r["restart"], r["runner_path"], r["gaze"])
        assert key not in rows, f"duplicated row {key}"
        rows[key] = (r["detected"], r["detection_step"], r["seed"])
    return rows


def _sweep_units(out: Path) -> dict[str, dict[str, np.ndarray]]:
    units = {}
    for f in sorted((out / "units").glob("*.npz")):
        u = budget_sweep.load_unit(f)
        units[f.name] = {k: u[k] for k in ("log_zc", "log_zr", "chaser_ess", "positions")}
    rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    keys = [(r["K"], r["L"], r["restart"]) for r in rows]
    assert len(keys) == len(set(keys)) == len(units), (keys, sorted(units))
    return units


# -- worker faults ---------------------------------------------------------------------------------
def _square_or_die_once(x: int, marker: str) -> int:
    """Kills its own worker process the first time it sees x == 3 (a marker file records it)."""
    if x == 3 and not os.path.exists(marker):
        Path(marker).write_text("killed")
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.05)
    return x * x


def test_pool_redoes_the_units_of_a_killed_worker(tmp_path: Path) -> None:
    marker = str(tmp_path / "killed")
    units = [(x, marker) for x in range(8)]
    got = dict((u[0], r) for u, r in run_units(_square_or_die_once, units, workers=2))
    assert Path(marker).exists()  # a worker really died
    assert got == {x: x * x for x in range(8)}  # every unit once, results as undisturbed


def _always_die(x: int) -> int:
    os.kill(os.getpid(), signal.SIGKILL)
    return x


def test_pool_gives_up_on_a_unit_that_always_kills_its_worker() -> None:
    from concurrent.futures.process import BrokenProcessPool

    with pytest.raises(BrokenProcessPool):
        list(run_units(_always_die, [(1,)], workers=2, max_retries=1))


def test_ctrl_c_leaves_no_orphan_workers(tmp_path: Path) -> None:
    # more work than can finish before the interrupt (units of seconds each), few units queued
    args = ["-K", "32", "-L", "8", "-T", "28", "--restarts", "12", "--workers", "2"]
    p = _popen("tournament.py", *args, "--out", tmp_path / "t")
    deadline = time.time() + 120
    workers: list[int] = []
    while time.time() < deadline and len(workers) < 3:  # resource tracker + 2 workers
        workers = _children(p.pid)
        time.sleep(0.2)
    assert len(workers) >= 3, workers
    time.sleep(1.0)
    os.kill(p.pid, signal.SIGINT)  # the main process only, as `kill -INT` would
    _, err = p.communicate(timeout=180)
    assert p.returncode == 130, err[-2000:]
    # the message is the last line apart from progress-bar refreshes (tqdm may flush one as its
    # bar is closed during the unwinding, after the message)
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip() and "|" not in ln]
    assert lines and lines[-1] == "error: interrupted", repr(err[-2000:])
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not [w for w in workers if _alive(w)]


def test_a_damaged_unit_file_is_discarded_and_redone(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    cfg = dict(pairs=((4, 2),), T=3, restarts=2, seed=1)
    budget_sweep.run_budget_sweep(budget_sweep.SweepConfig(out=out, **cfg))
    before = _sweep_units(out)
    victim = out / "units" / "4x2-r1.npz"
    victim.write_bytes(victim.read_bytes()[:200])  # half-written
    budget_sweep.run_budget_sweep(budget_sweep.SweepConfig(out=out, **cfg))
    after = _sweep_units(out)
    for name, arrays in before.items():
        for k, v in arrays.items():
            np.testing.assert_array_equal(after[name][k], v)


# -- SIGKILL at random moments ---------------------------------------------------------------------
def _kill_trials(
    script: str, argv: list[str], tmp_path: Path, trials: int, read: Any, seed: int
) -> dict[str, Any]:
    ref = tmp_path / "reference"
    t0 = time.perf_counter()
    _run(script, *argv, "--out", ref)
    ref_s = time.perf_counter() - t0
    expected = read(ref)
    rng = np.random.default_rng(seed)
    killed = 0
    kill_times = []
    for i in range(trials):
        out = tmp_path / f"trial{i}"
        # kill 1 to 3 times per trial at uniform moments of the run, then finish it
        for _ in range(int(rng.integers(1, 4))):
            p = _popen(script, *argv, "--out", out)
            delay = float(rng.uniform(0.0, ref_s))
            try:
                p.wait(timeout=delay)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
                killed += 1
                kill_times.append(delay)
        _run(script, *argv, "--out", out)
        got = read(out)
        if isinstance(expected, dict) and all(isinstance(v, tuple) for v in expected.values()):
            assert got == expected, f"trial {i}"
        else:
            assert sorted(got) == sorted(expected), f"trial {i}"
            for name, arrays in expected.items():
                for k, v in arrays.items():
                    np.testing.assert_array_equal(got[name][k], v, err_msg=f"trial {i} {name} {k}")
    return {
        "script": script,
        "trials": trials,
        "kills": killed,
        "reference_run_s": round(ref_s, 2),
        "kill_times_s": [round(t, 2) for t in kill_times],
        "identical_results": True,
    }


@pytest.mark.slow
def test_tournament_survives_sigkill_at_random_moments(tmp_path: Path) -> None:
    report = _kill_trials("tournament.py", TOURNAMENT, tmp_path, 20, _episodes, seed=0)
    print(json.dumps(report))
    assert report["kills"] >= 20


@pytest.mark.slow
def test_budget_sweep_survives_sigkill_at_random_moments(tmp_path: Path) -> None:
    report = _kill_trials("budget_sweep.py", SWEEP, tmp_path, 20, _sweep_units, seed=1)
    print(json.dumps(report))
    assert report["kills"] >= 20


@pytest.mark.slow
def test_tournament_survives_killed_workers(tmp_path: Path) -> None:
    argv = [*TOURNAMENT[:-1], "8", "--workers", "2"]
    _run("tournament.py", *argv, "--out", tmp_path / "reference")
    expected = _episodes(tmp_path / "reference")
    rng = np.random.default_rng(2)
    killed_workers = 0
    for i in range(5):
        out = tmp_path / f"trial{i}"
        p = _popen("tournament.py", *argv, "--out", out)
        time.sleep(float(rng.uniform(2.0, 4.0)))
        kids = [c for c in _children(p.pid) if "resource_tracker" not in _cmdline(c)]
        if kids and p.poll() is None:
            os.kill(kids[int(rng.integers(len(kids)))], signal.SIGKILL)
            killed_workers += 1
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err[-3000:]
        assert _episodes(out) == expected
    print(json.dumps({"worker_kill_trials": 5, "workers_killed": killed_workers}))
    assert killed_workers >= 3


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


# -- soak ------------------------------------------------------------------------------------------
def _rss_kb() -> int:
    return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def _fds() -> int:
    return len(os.listdir("/proc/self/fd"))


@pytest.mark.slow
def test_soak_env_steps_and_planner_decisions_keep_memory_flat() -> None:
    from planners import make_agent
    from pursuit_env import pursuit_v0
    from pursuit_env.config import AGENTS

    env = pursuit_v0.parallel_env()
    rng = np.random.default_rng(0)
    pool = rng.uniform(-1, 1, size=(4096, 2, 3)).astype(np.float32)

    def env_steps(n: int, seed: int) -> None:
        env.reset(seed=seed)
        for i in range(n):
            a = pool[i % len(pool)]
            _, _, term, trunc, _ = env.step({AGENTS[0]: a[0], AGENTS[1]: a[1]})
            if term[AGENTS[0]] or trunc[AGENTS[0]]:
                env.reset()

    env_steps(50_000, 0)  # warm-up
    rss0, fds0 = _rss_kb(), _fds()
    t0 = time.perf_counter()
    env_steps(1_000_000, 1)
    env_s = time.perf_counter() - t0
    rss_env = _rss_kb()

    def decisions(n: int, workers: int, seed: int) -> int:
        agent = make_agent("chaser", "smart", K=4, L=2, max_cycles=28, workers=workers)
        runner = make_agent("runner", "naive", max_cycles=28)
        e = pursuit_v0.parallel_env()
        made = 0
        episode = 0
        while made < n:
            obs, infos = e.reset(seed=seed + episode)
            agent.reset(seed=seed + episode)
            runner.reset(seed=seed + episode)
            while e.agents and made < n:
                acts = {
                    AGENTS[0]: agent.act(obs[AGENTS[0]], infos[AGENTS[0]]),
                    AGENTS[1]: runner.act(obs[AGENTS[1]], infos[AGENTS[1]]),
                }
                made += 1
                obs, _, _, _, infos = e.step(acts)
            episode += 1
        agent.close()
        runner.close()
        e.close()
        return made

    decisions(100, 1, 10_000)  # warm-up of the planner's caches
    decisions(30, 2, 15_000)  # and of multiprocessing (its resource tracker keeps one pipe)
    rss1, fds1 = _rss_kb(), _fds()
    t1 = time.perf_counter()
    decisions(1_500, 1, 20_000)
    decisions(500, 2, 30_000)  # with a worker pool
    plan_s = time.perf_counter() - t1
    rss2, fds2 = _rss_kb(), _fds()
    kids = [c for c in _children(os.getpid()) if "resource_tracker" not in _cmdline(c)]
    report = {
        "env_steps": 1_000_000,
        "env_s": round(env_s, 1),
        "rss_env_growth": round(rss_env / rss0 - 1, 4),
        "decisions": 2_000,
        "planner_s": round(plan_s, 1),
        "rss_planner_growth": round(rss2 / rss1 - 1, 4),
        "rss_kb": [rss0, rss_env, rss1, rss2],
        "open_fds": [fds0, fds1, fds2],
        "child_processes_left": len(kids),
    }
    print(json.dumps(report))
    assert rss_env / rss0 - 1 < 0.05, report
    assert rss2 / rss1 - 1 < 0.05, report
    assert fds2 <= fds1 and fds1 <= fds0 + 1, report
    assert not kids, report


def test_ompl_backend_leaks_no_objects_at_exit() -> None:
    """nanobind reports OMPL objects still alive at interpreter exit on stderr ("leaked")."""
    code = (
        "from planners import make_agent\n"
        "from pursuit_env import pursuit_v0\n"
        "env = pursuit_v0.parallel_env(max_cycles=6)\n"
        "c = make_agent('chaser', 'smart', K=4, L=2, max_cycles=6, rrt_backend='ompl')\n"
        "r = make_agent('runner', 'smarter', n_candidates=4, max_cycles=6, rrt_backend='ompl')\n"
        "obs, infos = env.reset(seed=0); c.reset(seed=1); r.reset(seed=2)\n"
        "while env.agents:\n"
        "    obs, _, _, _, infos = env.step({'chaser_0': c.act(obs['chaser_0'], infos['chaser_0']),"
        " 'runner_0': r.act(obs['runner_0'], infos['runner_0'])})\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 0, proc.stderr
    assert "leak" not in proc.stderr.lower(), proc.stderr


def test_ray_redoes_the_units_of_a_killed_worker(tmp_path: Path) -> None:
    """The Ray backend: a task whose worker process is SIGKILLed is rerun (``max_retries``);
    every unit's result arrives once, as undisturbed (skipped without the ``ray`` extra)."""
    ray = pytest.importorskip("ray")
    marker = str(tmp_path / "killed")
    units = [(x, marker) for x in range(6)]
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        got = dict(
            (u[0], r) for u, r in run_units(_square_or_die_once, units, workers=2, backend="ray")
        )
    finally:
        ray.shutdown()
    assert Path(marker).exists()  # a worker really died
    assert got == {x: x * x for x in range(6)}
