"""From a simulated identification experiment to a plot of the identified
paths, in Python (the README's example; tests/test_install.sh runs it on the
installed tree)."""
import mrsusp

rec = mrsusp.simulate(protocol="hold", hold=30, settle=2, fs=2000, seed=1)
# out= writes what `mrsusp identify -o` writes: frf.csv, summary.json and the
# figures (bode.png, coherence.png, psd.png, drawn by gnuplot).
res = mrsusp.identify(rec, window_length=25, out="paths_python", force=True)
peak = res.summary["max_abs_h"]["F_mr_fr"]
print("peak of |H| from %s: %.4g at %.3g Hz" % (res.inputs[0], peak["abs_h"], peak["f_hz"]))

try:  # your own figure, with Debian's python3-matplotlib
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("figures in paths_python/ (python3-matplotlib for plots of your own)")
else:
    ok = res.valid & ~res.removed
    for b, name in enumerate(res.inputs):
        plt.semilogy(res.f_hz[ok], abs(res.H[ok, 0, b]), ".-", label="a_sf / " + name)
    plt.xlim(0, 30)
    plt.xlabel("frequency [Hz]")
    plt.ylabel("|H| [(%s)/%s]" % (res.output_units[0], res.input_units[0]))
    plt.legend()
    plt.savefig("paths_python.png")
