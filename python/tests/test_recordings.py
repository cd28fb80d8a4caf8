"""Recordings in Python: simulate equals the CLI's simulate to the bit, files
read as the CLI reads them, arrays without copies, errors with the
library's message."""
import os
import warnings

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
    skipped = mrsusp.read_recording(F16_MAT)  # a 3 x N matrix: skipped unless split, noted
    assert "Acceleration_2" not in skipped and "Force" in skipped
    assert "'Acceleration'" in skipped.metadata["read_note_skipped"]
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


def test_bad_recordings_are_named(tmp_path):
    """A recording in memory that is not one raises TypeError or ValueError
    naming the argument, the channel or fs and what is expected; a dict
    without fs takes the option fs, as a file stating none does."""
    t = np.arange(4000) / 1000.0
    u, y = np.sin(7 * t), 2 * np.sin(7 * t)
    kw = dict(inputs=["u"], outputs=["y"], f0="none", window_length="all")
    with pytest.raises(TypeError, match=r"a recording .*not list"):
        mrsusp.identify([1, 2, 3])
    with pytest.raises(TypeError, match=r"a recording .*not numpy.ndarray"):
        mrsusp.identify(np.c_[u, y], fs=1000)
    ref = mrsusp.identify(mrsusp.Recording({"u": u, "y": y}, fs=1000.0), **kw)
    plain = mrsusp.identify({"u": u, "y": y}, fs=1000, **kw)
    assert np.array_equal(plain.H, ref.H)
    assert np.array_equal(mrsusp.identify(mrsusp.Recording({"u": u, "y": y}), fs=1000, **kw).H,
                          ref.H)
    with pytest.raises(ValueError, match=r"no sample rate.*option fs"):
        mrsusp.identify({"u": u, "y": y}, **kw)
    with pytest.raises(ValueError, match=r"no sample rate"):
        mrsusp.identify(mrsusp.Recording({"u": u, "y": y}), **kw)
    with pytest.raises(ValueError, match=r"fs: 500 Hz, but the recording's fs is 1000 Hz"):
        mrsusp.identify(mrsusp.Recording({"u": u, "y": y}, fs=1000.0), fs=500, **kw)
    bad_fs = mrsusp.Recording({"u": u, "y": y})
    bad_fs.fs = "fast"
    with pytest.raises(TypeError, match=r"fs is the sample rate \[Hz\], a number"):
        mrsusp.identify(bad_fs, **kw)
    with pytest.raises(ValueError, match=r"channel 'u': .*1-D.*shape \(4000, 2\)"):
        mrsusp.identify(mrsusp.Recording({"u": np.c_[u, u], "y": y}, fs=1000.0), **kw)
    with pytest.raises(TypeError, match=r"channel 'u': complex"):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # not numpy's ComplexWarning: refused
            mrsusp.identify(mrsusp.Recording({"u": u + 1j * u, "y": y}, fs=1000.0), **kw)
    with pytest.raises(TypeError, match=r"channel 'u': not numbers"):
        mrsusp.identify(mrsusp.Recording({"u": ["a"] * 4000, "y": y}, fs=1000.0), **kw)
    with pytest.raises(TypeError, match=r"channel names are strings, not 1"):
        mrsusp.identify({1: u, "y": y}, fs=1000, **kw)
    with pytest.raises(ValueError, match=r"no sample rate"):
        mrsusp.write_recording(mrsusp.Recording({"u": u}), tmp_path / "x.csv")
    # integers and float32 are numbers: converted to float64
    ints = mrsusp.Recording({"u": u.astype(np.float32), "y": (1000 * y).astype(np.int64)},
                            fs=1000.0)
    assert mrsusp.identify(ints, **kw).H.shape == ref.H.shape
