"""Recordings in Python: simulate equals the CLI's simulate to the bit, files
read as the CLI reads them, arrays without copies, errors with the
library's message."""
import os

import numpy as np
import pytest

import mrsusp
from conftest import F16_CSV, F16_MAT, SIM


def test_simulate_equals_cli(sim_file):
    rec = mrsusp.simulate(**SIM)
    ref = mrsusp.read_recording(sim_file)
    assert isinstance(rec, mrsusp.Recording)
    assert rec.fs == ref.fs == 2000.0
    assert list(rec) == list(ref)  # the same channels in the same order
    for name in ref:
        assert np.array_equal(rec[name], ref[name]), name  # bit for bit
        assert rec.units[name] == ref.units[name]
    for key in ("seed", "protocol", "t_hold", "z_sa_static_fr"):
        assert rec.metadata[key] == ref.metadata[key], key
    assert rec.report["n_samples"] == len(rec["a_sf"]) == 24000
    assert rec.units["a_sf"] == "m/s^2" and rec.units["F_sa_fr"] == "N"


def test_arrays_are_views_not_copies(sim_file):
    rec = mrsusp.read_recording(sim_file)
    a, b = rec["a_sf"], rec["F_sa_fr"]
    assert a.dtype == np.float64 and a.flags.c_contiguous
    assert not a.flags.owndata and a.base is not None  # the library's memory
    assert a.base is b.base  # one recording behind every channel
    del rec
    assert np.isfinite(a).all()  # the memory lives as long as an array does


def test_write_and_read_back(tmp_path):
    rec = mrsusp.simulate(**SIM)
    for name in ("r.csv", "r.mat"):
        mrsusp.write_recording(rec, tmp_path / name)
        back = mrsusp.read_recording(tmp_path / name)
        assert back.source.endswith(name)
        for ch in rec:
            assert np.array_equal(back[ch], rec[ch]), (name, ch)


def test_recording_by_hand_and_mapping():
    t = np.arange(4000) / 1000.0
    rec = mrsusp.Recording({"Force": np.sin(7 * t), "Acc": 2 * np.sin(7 * t)}, fs=1000.0,
                           units={"Force": "N"})
    assert rec.t[-1] == pytest.approx(3.999)
    assert "4000 samples" in repr(rec)


def test_f16_csv_and_mat(tmp_path):
    csv = mrsusp.read_recording(F16_CSV)
    assert csv.fs == 400.0 and len(csv["Force"]) == 73728
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.read_recording(F16_MAT)  # a 3 x N matrix: refused unless split
    assert "F16Data_FullMSine_Level1.mat" in str(e.value)
    mat = mrsusp.read_recording(F16_MAT, split_matrix=True)
    # the CSV prints 5 significant digits
    assert np.allclose(mat["Acceleration_2"], csv["Acceleration2"], rtol=1e-4, atol=1e-6)
    mapped = mrsusp.read_recording(F16_CSV, map={"u": "Force"})
    assert "u" in mapped and "Force" not in mapped


def test_read_errors_name_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,a_sf\n0,1\n0.001,x\n")
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.read_recording(bad)
    assert "bad.csv:3" in str(e.value) and e.value.status == "EFORMAT"
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.read_recording(tmp_path / "missing.csv")
    assert "missing.csv" in str(e.value)
    with pytest.raises(TypeError):
        mrsusp.read_recording(F16_CSV, bogus=1)
