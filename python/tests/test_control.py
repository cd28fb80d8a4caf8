"""The control module's entry points: the closed loop and the path models."""
import numpy as np
import pytest

import mrsusp


def test_controllers_listed():
    names = mrsusp.controllers()
    assert {"passive", "skyhook", "fxlms", "fxlms_broadband"} <= set(names)


def test_passive_run_metrics_are_its_recording():
    r = mrsusp.control_run("passive", duration=6.0, i_passive=0.5, eval_start=3.0,
                          running_window=1.0)
    assert r.controller == "passive"
    a = r.recording["a_sf"]
    t = r.recording.t
    span = t >= 3.0
    rms = np.sqrt(np.mean((a[span] - 0.0) ** 2))
    assert r.metrics.rms_a_sf == pytest.approx(rms, rel=1e-9)
    assert r.metrics.energy_violations == 0
    assert np.all(r.recording["i_cmd_fr"][span] == pytest.approx(0.5))
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.control_run("passive", duration=0.1)
    assert "duration" in str(e.value)
    with pytest.raises(mrsusp.Error):
        mrsusp.control_run("nonsense")
    with pytest.raises(TypeError):
        mrsusp.control_run("passive", nonsense=1)


def test_spath_fit_of_identified_paths(sim_file):
    ident = mrsusp.identify(sim_file, window_length=10)
    use = ident.valid & ~ident.removed
    model = mrsusp.spath_fit(ident.f_hz, ident.H[:, 0, 0], use=use,
                             coherence=ident.coherence[:, 0], name="r", order=(4, 4))
    assert model.kind == "iir" and model.name == "r" and len(model.a) == 5
    e = model.report.errors
    # The report's model response is the model's own.
    assert np.array_equal(model.response(e.f_hz), e.H_model)
    assert model.fxlms_condition_met == e.fxlms_condition_met
    with pytest.raises(mrsusp.Error) as err:
        mrsusp.spath_fit(ident.f_hz, ident.H[:, 0, 0], band=(300, 400))  # above fs/2
    assert err.value.status in ("ERANGE", "EINVAL")
