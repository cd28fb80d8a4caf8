"""mrsusp: semi-active vehicle suspensions with MR dampers, from Python.

The C library libmrsusp behind the ``mrsusp`` command line, with numpy
arrays in and out::

    import mrsusp
    rec = mrsusp.simulate(protocol="hold", hold=12, settle=2, fs=2000, seed=3)
    res = mrsusp.identify(rec, window_length=10)
    res.f_hz, res.H[:, 0, 0], res.coherence[:, 0], res.summary["max_abs_h"]

The keyword arguments of ``simulate``, ``identify``, ``fit`` and
``load_study`` are the options of the commands of the same name (``mrsusp
simulate --help``), spelled with ``_`` for ``-`` (``f_hold=12`` is
``--f-hold 12``; ``out="dir"`` is ``-o dir``): the library's option tables
read them, so they take the same values and give the same messages. A flag
takes True; a list option (``inputs``, ``band``, ``mass``) takes a list or
the comma-separated text; a repeatable option (``set``, ``map``,
``params``, ``exclude``) takes a list, and ``set`` and ``map`` also a dict
(``set={"m_s": 460}``, ``map={"F_sa_fr": "ForceRight"}``); every other
option takes one value (a list is refused). Parameter files and overrides
apply in the order given, as on the command line.

Arguments of the wrong kind raise TypeError (a list for a one-value option,
a recording that is not a mapping of real 1-D arrays) or ValueError (a
channel that is not 1-D, no sample rate), naming the argument, option or
channel. Refusals and errors of the library raise :class:`Error` with its
message, which names the file, line and column, channel, key or option at
fault (options as keyword arguments: ``window_length``, ``out``). Long
calls release the GIL; Ctrl-C stops them (KeyboardInterrupt), and
``progress=callable`` (``callable(fraction, stage)``; a true answer or an
exception stops) reports on them.

Arrays: a recording read or simulated is numpy arrays over the library's own
memory (no copy); results are copied once from the library's buffers.
"""
import json as _json
import os as _os

import numpy as _np

from . import _mrsusp
from ._mrsusp import Error

__version__ = _mrsusp.__version__

__all__ = ["Error", "Recording", "Result", "SPathModel", "read_recording", "write_recording",
           "simulate", "identify", "fit", "load_study", "parameters", "control_run",
           "controllers", "spath_fit", "spath_read", "options", "__version__"]


class Recording(dict):
    """A recording: channel name -> 1-D numpy array (float64, SI units), with

    - ``fs``: the sample rate [Hz];
    - ``units``: channel name -> unit string ("" when the file states none);
    - ``metadata``: key -> value strings (the seed, the simulator's settings,
      the file's ``# key = value`` lines, ...);
    - ``source``: the file it was read from (or None); ``t0``: the time of
      the first sample [s] in the file's own time axis;
    - ``report`` (simulated recordings): what the simulation reported.

    Build one by hand with ``Recording({"u": u, "y": y}, fs=1000.0)``; the
    functions also take a plain dict of channels, its sample rate then given
    as the option ``fs`` (``identify({"u": u, "y": y}, fs=1000.0, ...)``),
    as for a file that states none. Channels are real (a complex one is
    refused) and 1-D.
    """

    def __init__(self, channels=(), fs=None, units=None, metadata=None, source=None, t0=0.0):
        super().__init__(channels)
        self.fs = None if fs is None else float(fs)
        self.units = dict(units or {})
        self.metadata = dict(metadata or {})
        self.source = source
        self.t0 = float(t0)
        self.report = None

    @property
    def t(self):
        """The time of every sample [s] (t0 + i / fs)."""
        n = len(next(iter(self.values()))) if self else 0
        return self.t0 + _np.arange(n) / self.fs

    def __repr__(self):
        n = len(next(iter(self.values()))) if self else 0
        return "<mrsusp.Recording %d channels x %d samples at %g Hz%s>" % (
            len(self), n, self.fs or 0.0, " from %s" % self.source if self.source else "")


class Result(dict):
    """A result: a dict whose keys are also attributes (``res.H``, ``res["H"]``)."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def __dir__(self):
        return list(self.keys()) + list(super().__dir__())


def _recording(t):
    fs, channels, meta, source, t0 = t
    rec = Recording(((name, a) for name, unit, a in channels), fs=fs,
                    units={name: unit for name, unit, a in channels},
                    metadata=dict(meta), source=source, t0=t0)
    return rec


def _arg(rec_or_path):
    if isinstance(rec_or_path, (str, bytes, _os.PathLike)):
        return _os.fspath(rec_or_path)
    return rec_or_path


def _summary(d):
    s = d.get("summary")
    d["summary"] = _json.loads(s) if s else None
    return d


def read_recording(path, **options):
    """Read a recording file (CSV or MAT v5/v7.3) as ``mrsusp identify`` does.

    Options: ``fs`` (when the file states none), ``map`` (dict TO -> FROM or
    "TO=FROM" strings: rename channels), ``map_file``, and the reader's own:
    ``split_matrix`` (MAT: a matrix variable NAME becomes NAME_1..NAME_k),
    ``missing`` ("refuse", "drop", "interpolate"), ``units`` (dict channel ->
    unit, for files stating none or a wrong one), ``keep_units`` (no
    conversion to SI), ``time_channel``, ``delimiter``, ``decimal``.
    """
    return _recording(_mrsusp.read_recording(_os.fspath(path), **options))


def write_recording(rec, path, digits=0, mat73=False):
    """Write @rec to a .csv or .mat file (atomically), as ``simulate -o``."""
    _mrsusp.write_recording(rec, _os.fspath(path), digits=digits, mat73=mat73)


def simulate(**options):
    """Simulate the identification experiment: ``mrsusp simulate``'s options.

    Returns a :class:`Recording` (its ``report`` what the simulation
    reported: settled state residual, static deflections, achieved currents,
    steps). E.g. ``simulate(protocol="paper", config=2, seed=1)``,
    ``simulate(set={"m_s": 460}, params="car.cfg")``.
    """
    t, report = _mrsusp.simulate(**options)
    rec = _recording(t)
    rec.report = Result(report)
    return rec


def identify(rec_or_path, **options):
    """Identify the paths of a recording: ``mrsusp identify``'s options.

    ``inputs`` (default F_mr_fr, F_mr_fl), ``output`` or ``outputs`` (any
    number, all in one pass), the pipeline's settings, ``out=DIR`` to write
    frf.csv, summary.json and the figures as the CLI does. Returns a
    :class:`Result`:

    - ``f_hz`` (nf), ``H`` (nf x outputs x inputs, complex), ``coherence``
      (nf x outputs: the multiple coherence of each output), ``valid``,
      ``removed`` (bins in a removed harmonic band), ``cond``;
    - ``psd_inputs``, ``psd_outputs`` (after harmonic removal) and
      ``psd_inputs_before``, ``psd_outputs_before``;
    - ``inputs``, ``outputs``, ``input_units``, ``output_units`` (None:
      unknown), ``fs``, ``decimation``, ``window`` (start, length) [s],
      ``f0_hz``, ``removed_bands_hz``, ``signals`` (the processed window,
      inputs then outputs);
    - ``summary``: summary.json as a dict (the CLI's numbers: peaks,
      minima, coherence statistics, correlations, ...).
    """
    return Result(_summary(_mrsusp.identify(_arg(rec_or_path), **options)))


def fit(rec_or_path, **options):
    """Fit model parameters to a recording's |H|: ``mrsusp fit``'s options.

    Returns a :class:`Result` with ``params`` (the fitted parameter set,
    key -> value), ``start_params``, ``vars`` (per fitted key: members,
    start, fitted, factor, bounds), ``error_before``, ``error_after``,
    ``f_hz`` with ``absH_target``, ``absH_start``, ``absH_fitted`` (nf x
    paths), ``used``, and ``summary`` (summary.json). ``out=DIR`` writes
    fitted.cfg, summary.json and the figure.
    """
    d = _summary(_mrsusp.fit(_arg(rec_or_path), **options))
    d["used"] = d["used"].astype(bool)
    d["vars"] = [Result(v) for v in d["vars"]]
    return Result(d)


def load_study(**options):
    """The load study: ``mrsusp load-study``'s options (``mass=[380, 460]``).

    Returns a :class:`Result` with ``experiment`` and ``linear`` (the cases
    unloaded, then each mass: ``f_hz``, ``H`` (nf x 1 x 2: right, left),
    ``coherence``, ``valid``, ``first_resonance_hz``), ``compare_experiment``
    and ``compare_linear`` (per mass: magnitude ratio, phase change, the
    FxLMS condition) and ``summary`` (summary.json).
    """
    d = _summary(_mrsusp.load_study(**options))
    for key in ("experiment", "linear", "compare_experiment", "compare_linear"):
        if key in d:
            d[key] = [Result(c) for c in d[key]]
    return Result(d)


def parameters(**options):
    """The effective parameter set (key -> value) of ``params`` files and
    ``set`` overrides on top of the paper's values (``mrsusp params``)."""
    return _mrsusp.parameters(**options)


def options(command):
    """The keyword arguments of ``simulate``, ``identify``, ``fit`` or
    ``load-study``: (option as the CLI spells it, form, help)."""
    return _mrsusp.options(command)


def controllers():
    """The names of the control laws (control.h)."""
    return _mrsusp.controllers()


class SPathModel:
    """A model of a secondary (control-related) path (spath.h): an IIR
    ``z^-delay B/A`` or an FIR at the controller rate ``fs``.

    Attributes are the model's fields (``kind``, ``fs``, ``delay``, ``b``,
    ``a``, ``sos``, ``poles``, ``zeros``, ``modes`` (f_n, zeta),
    ``first_resonance_hz``, the fit's errors and verdicts
    ``criterion_met``, ``fxlms_condition_met``); ``report`` (from
    :func:`spath_fit`) has the errors per bin and the order search.
    """

    def __init__(self, raw, info, report=None):
        self.raw = raw
        self.info = info
        self.report = Result(report) if report else None
        if self.report and "errors" in self.report:
            self.report["errors"] = Result(self.report["errors"])

    def __getattr__(self, name):
        info = self.__dict__.get("info", {})
        if name in info:
            return info[name]
        raise AttributeError(name)

    def response(self, f_hz):
        """The model's frequency response at ``f_hz`` [Hz] (complex)."""
        return _mrsusp.spath_response(self.raw, _np.asarray(f_hz, dtype=float))

    def __repr__(self):
        i = self.info
        order = ("na=%d nb=%d" % (len(i["a"]) - 1, len(i["b"]) - 1)) if i["kind"] == "iir" \
            else "%d taps" % len(i["b"])
        return "<mrsusp.SPathModel %s %s %s at %g Hz>" % (i["name"] or "path", i["kind"], order,
                                                          i["fs"])


def spath_fit(f_hz, H, use=None, coherence=None, **options):
    """Fit a path model to an FRF (``mrs_spath_fit``): ``f_hz`` [Hz], complex
    ``H``, optional ``use`` mask and ``coherence``; options are the fields of
    ``mrs_spath_options``: ``name``, ``kind`` ("iir", "fir"), ``fs``,
    ``band`` (lo, hi), ``order`` (na, nb) or automatic, ``n_max``,
    ``delay``, ``delay_search``, ``taps``, ``fir_lambda``, the criterion's
    ``max_phase_error_deg``, ``max_magnitude_error_db``,
    ``coherence_min``, ...  Returns an :class:`SPathModel`."""
    (raw, info), report = _mrsusp.spath_fit(f_hz, H, use, coherence, **options)
    return SPathModel(raw, info, report)


def spath_read(path, name=None):
    """A path model from a spath.json (``name``: the path, None: the first)."""
    raw, info = _mrsusp.spath_read(_os.fspath(path), name)
    return SPathModel(raw, info)


def control_run(controller, **options):
    """Run a controller in closed loop on the simulator (``mrs_control_run``).

    ``controller``: one of :func:`controllers` ("passive", "skyhook",
    "fxlms", ...). Options are the fields of the settings structs
    (control.h): the scenario (``scenario`` "hold"/"sweep"/"multitone"/
    "random", ``duration``, ``sweep_f0``, ``sweep_f1``, ``tones``,
    ``road_rms``, ``road_band``, ``seed``; the plant's ``plant_fs``,
    ``integrator``, ``substeps``, ``f_hold``, ``hold_ramp``, ``sync_dip``,
    ``sync_duration``, ``sync_period``, ``settle``), the controller (``fs``,
    ``i_min``, ``i_max``, ``c_sky``, ``mu``, ``harmonics``, ``taps``,
    ``paths`` = (right, left) :class:`SPathModel` for FxLMS, ...), the loop
    (``tau_driver``, ``i_rear``, ``eval_start``, ``running_window``,
    ``record``), the plant's parameters (``params``, ``set``) and the
    controller's model (``design_params``, ``design_set``).

    Returns a :class:`Result` with ``metrics`` (RMS and Wk-weighted RMS of
    the body acceleration, harmonic amplitude, currents, convergence, the
    semi-active constraint), ``recording`` (a :class:`Recording`, or None),
    ``running_rms``, ``running_dt`` and ``weights`` (FxLMS snapshots).
    """
    d = _mrsusp.control_run(controller, **options)
    if d["recording"] is not None:
        d["recording"] = _recording(d["recording"])
    d["metrics"] = Result(d["metrics"])
    return Result(d)
