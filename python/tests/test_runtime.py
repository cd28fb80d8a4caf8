"""Long calls release the GIL, report progress and can be stopped."""
import threading
import time

import pytest

import mrsusp

LONG = dict(protocol="hold", hold=20, settle=2, fs=10000, seed=1)


def test_gil_released_during_simulate():
    done = threading.Event()
    out = {}

    def work():
        out["rec"] = mrsusp.simulate(**LONG)
        done.set()

    th = threading.Thread(target=work)
    t0 = time.perf_counter()
    th.start()
    spins = 0
    while not done.is_set():
        spins += 1  # runs only while the simulation has let go of the GIL
    th.join()
    elapsed = time.perf_counter() - t0
    assert len(out["rec"]["a_sf"]) == 200000  # 20 s at 10 kHz (settling not recorded)
    # Holding the GIL for the whole call would leave this loop a few
    # switch intervals (5 ms each) at most.
    assert spins > 1000, (spins, elapsed)


def test_progress_and_stopping():
    seen = []
    mrsusp.simulate(**LONG, progress=lambda f, stage: seen.append((f, stage)))
    assert len(seen) > 10 and seen[-1][0] == pytest.approx(1.0, abs=0.02)
    assert all(s == "simulate" for f, s in seen)
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.simulate(**LONG, progress=lambda f, s: f > 0.2)  # a true answer stops
    assert e.value.status == "EINTERRUPTED"

    class Stop(Exception):
        pass

    def boom(f, s):
        if f > 0.1:
            raise Stop()
    with pytest.raises(Stop):  # the callback's exception, as it was
        mrsusp.simulate(**LONG, progress=boom)
