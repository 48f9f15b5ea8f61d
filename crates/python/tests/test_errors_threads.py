"""Errors as Python exceptions carrying kinecon's messages, keywords checked, and the GIL
released while Rust works."""

import threading
import time

import numpy as np
import pytest

import kinecon
from conftest import BENCH, FOUR_DOF_MODEL, GAIT

MARKERS = BENCH / "markers_noisy_3mm.trc"
FORCES = BENCH / "external_forces.mot"


@pytest.fixture(scope="module")
def model():
    return kinecon.Model.from_file(FOUR_DOF_MODEL)


def test_missing_files_raise_kinecon_error_naming_them(model, tmp_path):
    missing = tmp_path / "no_such_trial.trc"
    for call in (
        lambda: kinecon.read_trc(missing),
        lambda: kinecon.read_markers(missing),
        lambda: kinecon.process(model, missing, FORCES),
        lambda: kinecon.Model.from_file(tmp_path / "no_such_model.json"),
        lambda: kinecon.process(model, MARKERS, tmp_path / "no_such_forces.mot"),
    ):
        with pytest.raises(kinecon.KineconError, match=r"no_such_"):
            call()
    assert issubclass(kinecon.KineconError, Exception)


def test_kinecons_messages(model, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x",\n  "bodies": [}\n')
    with pytest.raises(kinecon.KineconError, match=r"bad\.json.*line 2"):
        kinecon.Model.from_file(bad)
    # the subject01 walk lacks the four-DOF model's markers: named
    with pytest.raises(kinecon.KineconError, match=r"subject01_walk1\.trc.*B1_U"):
        kinecon.process(model, GAIT / "subject01_walk1.trc")
    with pytest.raises(kinecon.KineconError, match=r"metric.*expected identity, markers, mass or unit"):
        kinecon.process(model, MARKERS, FORCES, metric="bogus")
    with pytest.raises(kinecon.KineconError, match=r"end_blend_weight must be between 0 and 1"):
        kinecon.process(model, MARKERS, FORCES, end_blend_weight=2.0)
    with pytest.raises(kinecon.KineconError, match=r"--moments-in and --mass need a model"):
        kinecon.process(model, MARKERS, FORCES, mass=70.0)
    with pytest.raises(kinecon.KineconError, match=r"--sequence and --method"):
        kinecon.process(model, MARKERS, FORCES, sequence="driven", method="driven")


def test_unknown_keyword_is_named_with_the_accepted_ones(model):
    with pytest.raises(TypeError, match=r"'cutoff'.*cutoff_hz.*end_blend_weight.*mass"):
        kinecon.process(model, MARKERS, FORCES, cutoff=6.0)
    # the command's own file options have no keyword
    with pytest.raises(TypeError, match=r"'out'"):
        kinecon.process(model, MARKERS, FORCES, out="somewhere")
    with pytest.raises(TypeError, match=r"order must be an int"):
        kinecon.process(model, MARKERS, FORCES, order="four")
    assert "cutoff_hz" in kinecon.SETTINGS_KEYWORDS and len(kinecon.SETTINGS_KEYWORDS) == 17


def test_none_means_the_default(model):
    a = kinecon.process(model, MARKERS, FORCES)
    b = kinecon.process(model, MARKERS, FORCES, cutoff_hz=None, metric=None)
    assert a.settings == b.settings


def test_python_runs_while_process_runs(subject01_model, monkeypatch):
    """While a thread is inside the native process(), this thread keeps running Python: the
    time its loop runs (steps under 2 ms: a longer step is a wait, for the GIL or the CPU)
    while the other is in the call is a good part of the call's. With the GIL held through
    the call it is little (measured with the GIL held: 0.01–0.03 s of 0.2 s; released: 0.11
    s of 0.25 s, the rayon workers sharing the two cores)."""
    state = {"inside": False, "native_s": 0.0}
    native = kinecon._native.process

    def timed(*args, **kwargs):
        state["inside"] = True
        t = time.perf_counter()
        try:
            return native(*args, **kwargs)
        finally:
            state["native_s"] += time.perf_counter() - t
            state["inside"] = False

    monkeypatch.setattr(kinecon._native, "process", timed)
    done = threading.Event()

    def work():
        for _ in range(3):
            kinecon.process(
                subject01_model, GAIT / "subject01_walk1.trc", forces=GAIT / "subject01_walk1_grf.mot"
            )
        done.set()

    th = threading.Thread(target=work)
    th.start()
    last, was_inside, overlap = time.perf_counter(), False, 0.0
    while not done.is_set():
        now, inside = time.perf_counter(), state["inside"]
        if inside and was_inside and now - last < 0.002:
            overlap += now - last
        last, was_inside = now, inside
    th.join()
    print(f"ran {overlap:.3f} s of the {state['native_s']:.3f} s in process()")
    assert state["native_s"] > 0.06
    assert overlap > 0.2 * state["native_s"]


def test_two_threads_at_once(model):
    results = [None, None]

    def work(i):
        results[i] = kinecon.process(model, MARKERS, FORCES)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    a, b = results
    np.testing.assert_array_equal(a.joint_loads.values, b.joint_loads.values)
    single = kinecon.process(model, MARKERS, FORCES)
    np.testing.assert_array_equal(a.joint_loads.values, single.joint_loads.values)
