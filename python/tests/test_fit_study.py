"""fit and load_study from Python against the CLI's summary.json."""
import numpy as np

import mrsusp
from conftest import read_json

VOLATILE = ("command", "time_s", "source", "target_source")


def strip(d):
    if isinstance(d, dict):
        return {k: strip(v) for k, v in d.items() if k not in VOLATILE}
    if isinstance(d, list):
        return [strip(v) for v in d]
    return d


def test_fit_equals_cli(cli, sim_file, tmp_path):
    opts = ["--window-length", "10", "--fit-params", "c_us,zeta_res", "--max-evals", "6",
            "--threads", "1", "--no-figures"]
    cli("fit", sim_file, *opts, "-o", tmp_path / "cli")
    r = mrsusp.fit(sim_file, window_length=10, fit_params="c_us,zeta_res", max_evals=6,
                   threads=1)
    ref = read_json(tmp_path / "cli" / "summary.json")
    assert strip(r.summary) == strip(ref)
    assert r.error_after <= r.error_before
    assert [v.key for v in r.vars] == ["c_us", "zeta_res"]
    assert r.params["c_us_fr"] == r.vars[0].fitted["c_us_fr"]
    assert r.absH_fitted.shape == (len(r.f_hz), 2) and r.used.dtype == bool
    assert r.start_params["c_us_fr"] == mrsusp.parameters()["c_us_fr"]


def test_load_study_linear_equals_cli(cli, tmp_path):
    cli("load-study", "--linear-only", "--mass", "380,460", "--no-figures", "-o", tmp_path / "cli")
    r = mrsusp.load_study(linear_only=True, mass=[380, 460])
    assert strip(r.summary) == strip(read_json(tmp_path / "cli" / "summary.json"))
    assert len(r.linear) == 3 and len(r.compare_linear) == 2
    assert r.linear[2].m_s == 460.0 and r.linear[0].H.shape == (len(r.linear[0].f_hz), 1, 2)
    assert np.all(np.isfinite(r.compare_linear[1].magnitude_ratio))
    assert "experiment" not in r
