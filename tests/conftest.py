"""Shared test fixtures: the ../shared data folder (optional) and repo paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


def pytest_sessionstart(session):
    """One JIT warm-up for the whole session, before pytest-xdist starts its workers (its own
    ``pytest_sessionstart`` runs last): a tiny heap simulated and rendered compiles the
    engine's and the renderer's kernels into numba's cache (``cache=True``), about 45 s on a
    clean clone. Without it each worker and each process of a test's executor that reaches
    the engine first compiles them again, several at once on CI's two cores; with it they
    load them (about 1.5 s). Skipped in the workers: the controller has done it."""
    if hasattr(session.config, "workerinput"):
        return
    from reposekit.render import render_heap
    from reposekit.virtual import scenarios

    run = scenarios.reduced_cylinder_lift(seed=0, count=30, settle_time=0.01,
                                          lift_distance=0.002, final_settle=0.01).run()
    render_heap(run.positions, run.radii, run.body, floor_z=0.0, width=200, height=140)


def pytest_collection_modifyitems(session, config, items):
    """The longest files first. ``make test`` runs pytest-xdist a file per worker at a time,
    in this order (``--no-loadscope-reorder``): the long ones start at once and the short
    ones fill in around them, instead of a long file starting last and running alone. A
    file's cost is the sum of its slow tests': ``slow(cost_s=...)`` (CPU seconds on a CI
    machine, a scheduling hint only), 30 for a plain ``slow``."""
    cost: dict = {}
    for item in items:
        mark = item.get_closest_marker("slow")
        c = 0.0 if mark is None else float(mark.kwargs.get("cost_s", 30.0))
        cost[item.path] = cost.get(item.path, 0.0) + c
    items.sort(key=lambda item: -cost[item.path])  # (stable: each file keeps its order)


@pytest.fixture(scope="session")
def repo_dir() -> Path:
    return REPO


def _load_benchmark(name: str):
    """The script ``benchmarks/<name>.py`` as a module (the benchmarks are scripts, not a
    package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, REPO / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def load_benchmark():
    """:func:`_load_benchmark`, for the tests of what the benchmark scripts compute."""
    return _load_benchmark


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The ../shared folder beside the clone; tests that need it skip when it is absent."""
    if not SHARED.is_dir():
        pytest.skip(f"{SHARED} is absent (it exists in CI, not in a user's clone)")
    return SHARED


#: The paper's eight factors in Table 3 order.
PAPER_FACTORS = ["v_p", "G_p", "mu_s_pp", "mu_r_pp", "C_p", "mu_s_ps", "mu_r_ps", "C_s"]


@pytest.fixture(scope="session")
def paper_actual(shared_dir):
    """The paper's reference JSON, its Table 4 (coded), the Table 3 factors and Table 4 in
    actual units: ``(ref, table, factors, actual)``."""
    import json

    import pandas as pd

    from reposekit.rsm.factors import Factor

    ref = json.loads((shared_dir / "reference" / "paper_reference.json").read_text())
    table = pd.read_csv(shared_dir / "reference" / "paper_table4.csv")
    lv = ref["factors_table3"]["levels"]
    factors = [Factor(n, *(lv.get(n) or lv[n + "_MPa"])[::2]) for n in PAPER_FACTORS]
    actual = table.copy()
    for f in factors:
        actual[f.name] = f.decode(table[f.name])
    return ref, table, factors, actual


def _kill_then_resume(cmd: list[str], out: Path, finished: int) -> dict:
    """Run a loop command (``calibrate``, ``diagnose``), SIGKILL it once ``finished`` runs are
    in its ledger, then run it again to the end: what was finished before, how many runs had
    started, and the second run's completed process."""
    import os
    import signal
    import subprocess
    import time

    from reposekit.runs import Ledger

    env = dict(os.environ, MPLBACKEND="Agg")
    first = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    led = Ledger(out)
    deadline = time.monotonic() + 600
    while len(led.keys()) < finished and first.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert first.poll() is None, "the command ended before it could be killed"
    first.send_signal(signal.SIGKILL)
    first.wait()
    time.sleep(1.0)  # its workers die with it (PR_SET_PDEATHSIG)
    finished_before = set(led.keys())
    n_started_before = len(led.started())
    second = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    return {"out": out, "finished_before": finished_before,
            "n_started_before": n_started_before, "second": second, "ledger": led}


@pytest.fixture(scope="session")
def kill_then_resume():
    """:func:`_kill_then_resume`, for the loop commands' resume tests."""
    return _kill_then_resume


def _measure_scenes(kind: str, seeds, **override) -> list:
    """``(truth, measurement)`` of the generated scenes of ``kind`` (``reposekit.synth_scenes``)
    at ``seeds``, each measured as a photo (BGR, as OpenCV reads one); ``override`` replaces
    what a scene drew (e.g. ``noise=1.0``)."""
    from reposekit.imaging import measure
    from reposekit.synth_scenes import random_scene, scene_photo

    out = []
    for s in seeds:
        sc = scene_photo(**{**random_scene(s, kind), **override})
        out.append((sc.truth, measure(sc.image[:, :, ::-1])))
    return out


@pytest.fixture(scope="session")
def measure_scenes():
    """:func:`_measure_scenes`, for the scene and shadow test sets."""
    return _measure_scenes


def _se_honesty(results) -> tuple[float, float, int]:
    """Over the flanks of ``(truth, measurement)`` pairs measured where the truth has an
    angle: the rms of error over standard error, the share within two standard errors, and
    the number of flanks (1, 0.95 and any for honest standard errors)."""
    z = np.array([(getattr(m, f"{s}_deg") - t[f"{s}_deg"]) / getattr(m, f"{s}_se_deg")
                  for t, m in results if m.ok for s in ("left", "right")
                  if getattr(m, f"{s}_deg") is not None and t[f"{s}_deg"] is not None])
    return float(np.sqrt(np.mean(z * z))), float(np.mean(np.abs(z) <= 2.0)), int(z.size)


@pytest.fixture(scope="session")
def se_honesty():
    """:func:`_se_honesty`, for the accuracy tests' standard errors."""
    return _se_honesty


def _assert_flank_refused(m, side: str, reason: str, truth: dict) -> None:
    """``side``'s flank was refused for ``reason`` and its angle not reported: the picture
    refused, or that flank alone with the other measured alone (then within 1 deg of
    ``truth``)."""
    assert getattr(m, f"{side}_deg") is None, (side, getattr(m, f"{side}_deg"))
    said = m.refused_flanks.get(side, "") if m.ok else m.error
    assert reason in said, said
    if m.ok:
        other = "right" if side == "left" else "left"
        assert abs(getattr(m, f"{other}_deg") - truth[f"{other}_deg"]) <= 1.0, m.summary()


@pytest.fixture(scope="session")
def assert_flank_refused():
    """:func:`_assert_flank_refused`, for the tests of the scene gates."""
    return _assert_flank_refused


@pytest.fixture
def hide_hue(monkeypatch):
    """A call that makes ``measure`` read bench scenes without the chromaticity term of the
    contour's evidence (colour distance and roughness alone), as it read them before it had
    one; for the rest of the test. (The row's last placement, where the colour is half way
    from the table's to the heap's, still sees their colours whole.)"""
    from reposekit.imaging import scene

    return lambda: monkeypatch.setattr(scene, "CHROMA_FLOOR", float("inf"))


@pytest.fixture
def read_bands_as_before(monkeypatch):
    """A call that makes ``measure`` read a bench scene's bands, for the rest of the test, as
    it did before the margins' own pattern raised the evidence needed
    (:func:`reposekit.imaging.scene._pattern_floor`) and before the light's field was
    fitted from a 1.5 % departure (4 % then): the outlines some gates' tests were found on,
    read as they were (read now, their flanks are traced)."""
    import functools

    from reposekit.imaging import scene

    def read_so():
        monkeypatch.setattr(scene, "_illumination_gain",
                            functools.partial(scene._illumination_gain, min_gain=0.04))
        monkeypatch.setattr(scene, "_pattern_floor",
                            lambda evidence, *args, **kwargs: np.ones_like(evidence))

    return read_so


@pytest.fixture
def hue_blind(hide_hue):
    """The whole test reads bench scenes without their hue (:func:`hide_hue`). The scene
    gates' tests were found on outlines so read, where a heap of the table's gray could
    not be traced: a gate judges an outline whatever its evidence is made of, and these
    are outlines that show each gate at work (read with their hue, most are now traced)."""
    hide_hue()
