"""The keyword arguments are the CLI's options: every option --help shows is
one, with the CLI's rules and messages (named as keyword arguments)."""
import re

import numpy as np
import pytest

import mrsusp
from conftest import SIM


def help_options(cli, command):
    """The options of `mrsusp COMMAND --help`, from its text."""
    text = cli(command, "--help").stdout
    return {m.group(1) for m in re.finditer(r"^ +(-[-a-z0-9]+|-[a-z])", text, re.M)}


@pytest.mark.parametrize("command", ["simulate", "identify", "fit", "load-study"])
def test_every_cli_option_is_a_keyword(cli, command):
    shown = help_options(cli, command) - {"-h", "--help"}
    taken = {o for o, form, doc in mrsusp.options(command)} - {"-h", "--help"}
    assert shown == taken
    assert "--outputs" in taken or command != "identify"


def test_values_rules_and_messages():
    # The CLI's words: auto, all; lists as lists or text.
    r = mrsusp.simulate(**SIM, noise_accel=0.01, no_truth=True)
    assert "F_mr_fr" not in r and "a_sf" in r
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.simulate(hold=-1)
    assert e.value.status == "EINVAL" and "t_hold" in str(e.value)
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.simulate(protocol="sideways")
    assert "protocol" in str(e.value) and "sideways" in str(e.value)
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.simulate(seed=2 ** 31)  # the CLI's own range (31-bit seeds)
    assert "seed" in str(e.value) and "--seed" not in str(e.value)
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.simulate(fs="abc")
    assert str(e.value).startswith("fs")
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.simulate(bogus=3)
    assert "bogus" in str(e.value)
    with pytest.raises(TypeError):
        mrsusp.simulate(no_clip="yes")  # a flag takes True/False
    with pytest.raises(TypeError):
        mrsusp.simulate(out="rec.csv")  # recordings are returned; write_recording writes


def test_parameters_in_order(tmp_path):
    cfg = tmp_path / "car.cfg"
    cfg.write_text("m_s = 400.0;\n")
    assert mrsusp.parameters(set={"m_s": 460})["m_s"] == 460.0
    # files and overrides apply in the order given, as on the command line
    assert mrsusp.parameters(params=str(cfg), set={"m_s": 420})["m_s"] == 420.0
    assert mrsusp.parameters(set={"m_s": 420}, params=str(cfg))["m_s"] == 400.0
    p = mrsusp.parameters(set={"c_us": 450, "bw_gamma": [1, 2, 3, 4]})
    assert p["c_us_rl"] == 450.0 and p["bw_gamma_2"] == 3.0
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.parameters(set={"nope": 1})
    assert "nope" in str(e.value)
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.parameters(set={"m_s": -3})
    assert "m_s" in str(e.value)


def test_identify_options(sim_file):
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.identify(sim_file, output="a_sf", outputs=["a_sf"])
    assert "output and outputs" in str(e.value)
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.identify(sim_file, nperseg=1)
    assert "nperseg" in str(e.value)
    r = mrsusp.identify(sim_file, window_length="all", f0="exciter", band=(2, 20))
    assert r.window[1] == pytest.approx(12.0) and 11.5 < r.f0_hz < 12.1
    assert r.summary["coherence"]["band_hz"] == [2, 20]


def test_one_value_options_refuse_lists(sim_file):
    """An option that takes one value refuses a list (the CLI would let the
    last one win); list and repeatable options take lists."""
    with pytest.raises(TypeError, match=r"window_length: takes one value.*\[5, 8\]"):
        mrsusp.identify(sim_file, window_length=[5, 8])
    with pytest.raises(TypeError, match=r"nperseg: takes one value"):
        mrsusp.identify(sim_file, nperseg=(512,))
    with pytest.raises(TypeError, match=r"f0: takes one value"):
        mrsusp.identify(sim_file, f0=["none"])
    with pytest.raises(TypeError, match=r"seed: takes one value"):
        mrsusp.simulate(**dict(SIM, seed=np.array([1, 2])))
    with pytest.raises(TypeError, match=r"no_figures: a flag takes True or False"):
        mrsusp.identify(sim_file, no_figures=[True])
    with pytest.raises(TypeError, match=r"split_matrix: a flag takes True or False"):
        mrsusp.read_recording(sim_file, split_matrix=[1])
    # one value as a numpy scalar or 0-d array; lists where the option takes them
    r = mrsusp.identify(sim_file, window_length=np.array(10.0), nperseg=np.int64(2048),
                        band=[2, 20], inputs=("F_mr_fr", "F_mr_fl"), outputs=np.array(["a_sf"]))
    assert r.window[1] == 10.0 and r.summary["coherence"]["band_hz"] == [2, 20]
    forms = {o: f for o, f, doc in mrsusp.options("fit")}
    assert forms["--exclude"] == "repeated"  # "repeatable" in its help: a list gives each
    assert forms["--window-length"] == "value" and forms["--band"] == "joined"


def test_messages_name_options_as_keywords(sim_file, tmp_path):
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.identify(sim_file, help=True)
    assert "(see 'mrsusp identify --help')" in str(e.value)  # a command to run, as it is
    with pytest.raises(mrsusp.Error) as e:
        mrsusp.identify(sim_file, window_length="abc")
    assert str(e.value).startswith("window_length: ") and "--" not in str(e.value)
