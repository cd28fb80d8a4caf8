"""identify from Python against the CLI's files on the same recordings:
frf.csv's 17 digits are the doubles, so the comparisons are exact."""
import numpy as np
import pytest

import mrsusp
from conftest import F16_CSV, read_frf, read_json

ACC = ["Acceleration1", "Acceleration2", "Acceleration3"]


def check_against_frf(r, frf, single_output=True):
    meta, cols = read_frf(frf)
    assert np.array_equal(r.f_hz, cols["f_Hz"])
    for o, y in enumerate(r.outputs):
        for b, x in enumerate(r.inputs):
            s = x if single_output else "%s_to_%s" % (x, y)
            assert np.array_equal(r.H[:, o, b].real, cols["reH_" + s]), s
            assert np.array_equal(r.H[:, o, b].imag, cols["imH_" + s]), s
        c = "coherence" if single_output else "coherence_" + y
        assert np.array_equal(r.coherence[:, o], cols[c]), c
    assert np.array_equal(r.valid, cols["valid"] == 1)
    assert np.array_equal(r.removed, cols["removed"] == 1)


def same_summary(a, b):
    for d in (a, b):
        d.pop("command", None)
    assert a == b


def test_identify_equals_cli(cli, sim_file, tmp_path):
    cli("identify", sim_file, "--window-length", "10", "--no-figures", "-o", tmp_path / "cli")
    r = mrsusp.identify(sim_file, window_length=10)
    assert r.H.shape == (len(r.f_hz), 1, 2) and r.H.dtype == np.complex128
    assert r.inputs == ["F_mr_fr", "F_mr_fl"] and r.outputs == ["a_sf"]
    assert r.output_units == ["m/s^2"] and r.input_units == ["N", "N"]
    check_against_frf(r, tmp_path / "cli" / "frf.csv")
    same_summary(r.summary, read_json(tmp_path / "cli" / "summary.json"))
    # A recording in memory gives the same as its file.
    rec = mrsusp.read_recording(sim_file)
    r2 = mrsusp.identify(rec, window_length=10)
    assert np.array_equal(r2.H, r.H) and np.array_equal(r2.coherence, r.coherence)


def test_identify_out_writes_what_the_cli_writes(cli, sim_file, tmp_path):
    cli("identify", sim_file, "--window-length", "10", "--no-render", "-o", tmp_path / "cli")
    r = mrsusp.identify(sim_file, window_length=10, no_render=True, out=tmp_path / "py")
    for f in ("frf.csv", "summary.json", "bode.csv", "bode.gp", "coherence.gp", "psd.gp",
              "params.cfg", "command.txt"):
        assert (tmp_path / "py" / f).exists(), f
    a = (tmp_path / "py" / "bode.csv").read_text()
    assert a == (tmp_path / "cli" / "bode.csv").read_text()
    cmd = (tmp_path / "py" / "command.txt").read_text()
    assert cmd.startswith("mrsusp identify %s --window-length 10 --no-render -o " % sim_file)
    assert r.summary == read_json(tmp_path / "py" / "summary.json")
    with pytest.raises(mrsusp.Error) as e:  # not over a folder of someone else's
        (tmp_path / "mine").mkdir()
        (tmp_path / "mine" / "notes.txt").write_text("keep")
        mrsusp.identify(sim_file, window_length=10, out=tmp_path / "mine")
    assert e.value.status == "EEXIST" and (tmp_path / "mine" / "notes.txt").exists()


def test_f16_three_outputs_in_one_run(cli, tmp_path):
    common = ["--inputs", "Force", "--f0", "none", "--window-length", "all", "--no-figures"]
    cli("identify", F16_CSV, *common, "--outputs", ",".join(ACC), "-o", tmp_path / "cli")
    r = mrsusp.identify(F16_CSV, inputs=["Force"], outputs=ACC, f0="none",
                        window_length="all")
    assert r.H.shape == (len(r.f_hz), 3, 1)
    assert r.output_units == [None, None, None]  # the file states none
    check_against_frf(r, tmp_path / "cli" / "frf.csv", single_output=False)
    same_summary(r.summary, read_json(tmp_path / "cli" / "summary.json"))
    # Each output as its own run: the same numbers, bit for bit.
    for o, y in enumerate(ACC):
        one = mrsusp.identify(F16_CSV, inputs="Force", output=y, f0="none",
                              window_length="all")
        assert np.array_equal(one.H[:, 0, 0], r.H[:, o, 0]), y
        assert np.array_equal(one.coherence[:, 0], r.coherence[:, o]), y


def test_identify_errors(sim_file):
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.identify(sim_file, outputs=["a_sf", "nothing"])
    assert e.value.status == "ENOTFOUND" and "nothing" in str(e.value)
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.identify(sim_file, window_length=100)
    assert e.value.status == "ESHORT"
    with pytest.raises(TypeError):
        mrsusp.identify(12)
