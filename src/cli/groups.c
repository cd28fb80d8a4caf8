/* The option groups several commands share, each defined once: the
 * simulator (simulate, load-study, fit), the identification pipeline and its
 * window (identify, fit, load-study), reading a recording (identify, fit),
 * the model (every command) and a result folder (identify, fit, load-study).
 * Ranges are the library's (mrs_sim_config_validate, mrs_identify, ...),
 * except where a value would collide with a sentinel of the settings
 * ("0 = default", "< 0 = automatic"). */
#include <limits.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "mrsusp/ident.h"
#include "mrsusp/plot.h"
#include "mrsusp/sim.h"
#include "options.h"

/* FLAG and CHOICE store an int into these enum fields. */
_Static_assert(sizeof(mrs_window_type) == sizeof(int), "enum size");
_Static_assert(sizeof(mrs_protocol) == sizeof(int), "enum size");

/* ---- the simulator (mrs_sim_config) ---------------------------------------- */

static mrs_status call_protocol(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    mrs_sim_config *cfg = base;
    mrs_error e;
    mrs_error_clear(&e);
    if (mrs_protocol_parse(arg, &cfg->protocol, &e))
        return cli_refused(o, &e, err);
    return MRS_OK;
}

static mrs_status call_config(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    long k;
    mrs_status st = cli_opt_whole(o, arg, &k, err);
    if (st)
        return st;
    mrs_error e;
    mrs_error_clear(&e);
    if (mrs_sim_config_paper_currents(base, k < INT_MIN || k > INT_MAX ? 0 : (int)k, &e))
        return cli_refused(o, &e, err);
    return MRS_OK;
}

static mrs_status call_rear_current(const cli_opt *o, const char *arg, void *base,
                                    mrs_error *err)
{
    mrs_sim_config *cfg = base;
    double x;
    mrs_status st = cli_opt_number(o, arg, &x, err);
    if (!st)
        cfg->i_rear[0] = cfg->i_rear[1] = x;
    return st;
}

static mrs_status call_integrator(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    mrs_sim_config *cfg = base;
    const mrs_integrator_type *t = mrs_integrator_lookup(arg);
    if (!t) {
        char l[64];
        return mrs_error_set(err, MRS_EINVAL, "%s: unknown integrator '%s' (fast, rk4, rkf45)",
                             cli_opt_label(o, l, sizeof l), arg);
    }
    cfg->integrator = t;
    return MRS_OK;
}

#define SIM(f) offsetof(mrs_sim_config, f)

const cli_opt CLI_SIM_PROTOCOL[] = {
    {.kind = CLI_CALL, .name = "protocol", .arg = "paper|hold", .call = call_protocol,
     .help = "paper (default): spin-up to 15 Hz, 15 s, down to the hold frequency, 60 s hold "
             "with synchronisation dips, stop, idle; hold: settle, then hold at --f-hold for "
             "--hold seconds"},
    {.kind = CLI_DOUBLE, .name = "f-hold", .offset = SIM(f_hold), .arg = "HZ",
     .help = "hold frequency (default 12; the dips make the mean 11.9)"},
    {.kind = CLI_DOUBLE, .name = "hold", .offset = SIM(t_hold), .arg = "S",
     .help = "hold duration (default 60)"},
    {.kind = CLI_DOUBLE, .name = "f-high", .offset = SIM(f_high), .arg = "HZ",
     .help = "paper: first plateau frequency (default 15)"},
    {.kind = CLI_DOUBLE, .name = "ramp-up", .offset = SIM(t_ramp_up), .arg = "S",
     .help = "paper: spin-up from rest to --f-high (default 3)"},
    {.kind = CLI_DOUBLE, .name = "high", .offset = SIM(t_high), .arg = "S",
     .help = "paper: time at --f-high (default 15)"},
    {.kind = CLI_DOUBLE, .name = "ramp-down", .offset = SIM(t_ramp_down), .arg = "S",
     .help = "paper: from --f-high down to the hold frequency (default 2)"},
    {.kind = CLI_DOUBLE, .name = "stop", .offset = SIM(t_stop), .arg = "S",
     .help = "paper: from the hold frequency down to rest (default 3)"},
    {.kind = CLI_DOUBLE, .name = "idle", .offset = SIM(t_idle), .arg = "S",
     .help = "paper: exciters at rest at the end (default 7)"},
    {.kind = CLI_DOUBLE, .name = "hold-ramp", .offset = SIM(t_hold_ramp), .arg = "S",
     .help = "hold: ramp from rest to the hold frequency before the hold (default 0)"},
    {.kind = CLI_DOUBLE, .name = "phase-offset", .offset = SIM(phase_offset), .arg = "RAD",
     .help = "phase of the left exciter relative to the right (default 0)"},
    {.kind = CLI_DOUBLE, .name = "sync-dip", .offset = SIM(sync_dip), .arg = "HZ",
     .help = "depth of the synchronisation slow-downs (default 0.4; 0: none)"},
    {.kind = CLI_DOUBLE, .name = "sync-duration", .offset = SIM(sync_duration), .arg = "S",
     .help = "length of one slow-down (default 4)"},
    {.kind = CLI_DOUBLE, .name = "sync-period", .offset = SIM(sync_period), .arg = "S",
     .help = "time between slow-downs (default 4)"},
    {0}};

const cli_opt CLI_SIM_CURRENTS[] = {
    {.kind = CLI_CALL, .name = "config", .arg = "1|2|3|4", .call = call_config,
     .help = "the paper's configurations, mean/std A: 0.12/0.08, 0.36/0.15 (default), "
             "0.59/0.24, 0.78/0.32"},
    {.kind = CLI_DOUBLE, .name = "current-mean", .offset = SIM(current_mean), .arg = "A",
     .help = "mean front current (default 0.36)"},
    {.kind = CLI_DOUBLE, .name = "current-std", .offset = SIM(current_std), .arg = "A",
     .help = "standard deviation (default 0.15; 0: constant current)"},
    {.kind = CLI_DOUBLE, .name = "current-bandwidth", .offset = SIM(current_bandwidth),
     .arg = "HZ", .help = "band limit of the Gaussian noise (default 25)"},
    {.kind = CLI_CALL, .name = "rear-current", .arg = "A", .call = call_rear_current,
     .help = "current of both rear dampers (default 0)"},
    /* Seeds are recorded and read back as 31-bit numbers. */
    {.kind = CLI_ULONG, .name = "seed", .offset = SIM(seed), .arg = "N",
     .check = CLI_MIN | CLI_MAX, .lo = 0, .hi = 2147483647.0,
     .help = "seed of the currents and sensor noise (default 1)"},
    {0}};

const cli_opt CLI_SIM_INTEGRATION[] = {
    {.kind = CLI_CALL, .name = "integrator", .arg = "fast|rk4|rkf45", .call = call_integrator,
     .help = "fast (default): fixed-step 4th-order Adams-Bashforth with the exact Bouc-Wen "
             "flow, at least --substeps steps per sample and steps of at most 0.1 ms; rk4: "
             "fixed-step classical RK4; rkf45: GSL adaptive Runge-Kutta-Fehlberg (the paper's)"},
    {.kind = CLI_UINT, .name = "substeps", .offset = SIM(substeps), .arg = "N",
     .help = "fast, rk4: at least this many steps per sample (default 1)"},
    {.kind = CLI_DOUBLE, .name = "rtol", .offset = SIM(rtol), .arg = "X",
     .help = "rkf45: relative tolerance (default 1e-6)"},
    {.kind = CLI_DOUBLE, .name = "atol", .offset = SIM(atol), .arg = "X",
     .help = "rkf45: absolute tolerance (default 1e-6)"},
    {.kind = CLI_ULONG, .name = "max-steps", .offset = SIM(max_steps), .arg = "N",
     .help = "rkf45: most steps per output interval (default 100000)"},
    {.kind = CLI_DOUBLE, .name = "settle", .offset = SIM(settle_time), .arg = "S",
     .help = "settling under gravity before the experiment (default 10)"},
    {0}};

const cli_opt CLI_SIM_SENSORS[] = {
    {.kind = CLI_DOUBLE, .name = "fs", .offset = SIM(fs), .arg = "HZ",
     .help = "sample rate (default 10000)"},
    {.kind = CLI_FLAG, .name = "no-clip", .offset = SIM(sensor_clip), .ival = 0,
     .help = "ideal sensors (no range clipping)"},
    {.kind = CLI_DOUBLE, .name = "noise-current", .offset = SIM(noise_current), .arg = "A",
     .help = "current sensor noise, standard deviation (default 0)"},
    {.kind = CLI_DOUBLE, .name = "noise-force", .offset = SIM(noise_force), .arg = "N",
     .help = "force sensor noise, standard deviation (default 0)"},
    {.kind = CLI_DOUBLE, .name = "noise-lvdt", .offset = SIM(noise_lvdt), .arg = "M",
     .help = "deflection (LVDT) noise, standard deviation (default 0)"},
    {.kind = CLI_DOUBLE, .name = "noise-accel", .offset = SIM(noise_accel), .arg = "M/S2",
     .help = "accelerometer noise, standard deviation (default 0)"},
    {.kind = CLI_UINT, .name = "quant-bits", .offset = SIM(quant_bits), .arg = "N",
     .help = "ADC resolution over each sensor's range (default 0: off)"},
    {.kind = CLI_FLAG, .name = "no-truth", .offset = SIM(record_truth), .ival = 0,
     .help = "leave out the simulation-only F_mr_* and rear F_sa_*"},
    {.kind = CLI_FLAG, .name = "tires", .offset = SIM(record_tires), .ival = 1,
     .help = "add the tire forces F_t_* (simulation only)"},
    {0}};

/* ---- the identification pipeline (mrs_ident_settings) ---------------------- */

static mrs_status call_f0(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    mrs_ident_settings *s = base;
    static const struct {
        const char *word;
        mrs_f0_source src;
    } words[] = {{"auto", MRS_F0_SPECTRUM}, {"exciter", MRS_F0_EXCITER}, {"none", MRS_F0_NONE}};
    for (size_t k = 0; k < sizeof words / sizeof words[0]; k++)
        if (strcmp(arg, words[k].word) == 0) {
            s->f0_source = words[k].src;
            return MRS_OK;
        }
    mrs_status st = cli_opt_number(o, arg, &s->f0, err);
    if (!st)
        s->f0_source = MRS_F0_FIXED;
    return st;
}

static const cli_word WELCH_WINDOWS[] = {{"hamming", MRS_WINDOW_HAMMING},
                                         {"hann", MRS_WINDOW_HANN},
                                         {"hann-periodic", MRS_WINDOW_HANN_PERIODIC},
                                         {"rect", MRS_WINDOW_RECTANGULAR},
                                         {"rectangular", MRS_WINDOW_RECTANGULAR},
                                         {NULL, 0}};

#define IDENT(f) offsetof(mrs_ident_settings, f)

const cli_opt CLI_PIPELINE[] = {
    {.kind = CLI_NAMES, .name = "inputs", .offset = IDENT(inputs), .offset2 = IDENT(n_inputs),
     .max = MRS_IDENT_MAX_INPUTS, .arg = "A,B,...",
     .help = "input channels (default F_mr_fr,F_mr_fl; an input F_mr_<c> is computed from "
             "F_sa_<c> and z_sa_<c> when both exist)"},
    {.kind = CLI_STRING, .name = "output", .offset = IDENT(output), .arg = "NAME",
     .help = "output channel (default a_sf)"},
    {.kind = CLI_FLAG, .name = "no-spring-compensation", .offset = IDENT(spring_compensation),
     .ival = 0, .help = "use F_mr_<c> channels as they are"},
    {.kind = CLI_DOUBLE, .name = "fs-target", .offset = IDENT(fs_target), .arg = "HZ",
     .help = "decimate to about this rate (default 1000; no decimation when the recording is "
             "not above 1.5x this)"},
    {.kind = CLI_DOUBLE, .name = "aa-cutoff", .offset = IDENT(aa_cutoff), .arg = "HZ",
     .help = "anti-alias Butterworth cut-off (default 100)"},
    {.kind = CLI_UINT, .name = "aa-order", .offset = IDENT(aa_order), .arg = "N",
     .help = "its order (default 8)"},
    {.kind = CLI_FLAG, .name = "causal", .offset = IDENT(aa_zero_phase), .ival = 0,
     .help = "causal instead of zero-phase anti-alias filtering"},
    {.kind = CLI_CALL, .name = "f0", .arg = "HZ|exciter|auto|none", .call = call_f0,
     .help = "road fundamental for harmonic removal (default 11.9; exciter: mean of "
             "f_exc_r/f_exc_l; auto: from the spectrum; none: no harmonic and no DC removal)"},
    {.kind = CLI_DOUBLE, .name = "band-halfwidth", .offset = IDENT(band_halfwidth), .arg = "HZ",
     .help = "half-width of each removed band (default 0.4)"},
    {.kind = CLI_FLAG, .name = "keep-dc", .offset = IDENT(keep_dc), .ival = 1,
     .help = "do not remove the DC bin"},
    /* < 0 stands for every lag */
    {.kind = CLI_DOUBLE, .name = "maxlag", .offset = IDENT(maxlag), .arg = "S",
     .check = CLI_MIN, .lo = 0.0,
     .help = "largest lag of the max normalised cross-correlation (default: every lag, as "
             "MATLAB xcorr)"},
    {.kind = CLI_CHOICE, .name = "welch-window", .offset = IDENT(welch.window), .arg = "W",
     .words = WELCH_WINDOWS,
     .help = "hamming (default, symmetric), hann, hann-periodic, rect"},
    /* 0 stands for the default length, a negative overlap for half a segment */
    {.kind = CLI_SIZE, .name = "nperseg", .offset = IDENT(welch.nperseg), .arg = "N",
     .check = CLI_MIN, .lo = 1, .help = "Welch segment length (default floor(N/4.5))"},
    {.kind = CLI_LONG, .name = "noverlap", .offset = IDENT(welch.noverlap), .arg = "N",
     .check = CLI_MIN, .lo = 0, .help = "overlap (default floor(nperseg/2))"},
    {.kind = CLI_SIZE, .name = "nfft", .offset = IDENT(welch.nfft), .arg = "N",
     .check = CLI_MIN, .lo = 1, .help = "FFT length (default max(256, 2^ceil(log2 nperseg)))"},
    {.kind = CLI_FLAG, .name = "detrend", .offset = IDENT(welch.detrend_mean), .ival = 1,
     .help = "remove each segment's mean (default: none, as MATLAB)"},
    {.kind = CLI_DOUBLE, .name = "cond-max", .offset = IDENT(h1.cond_max), .arg = "X",
     .help = "flag bins whose input-spectrum condition number exceeds X (default 1e12)"},
    {.kind = CLI_PAIR, .name = "band", .offset = IDENT(band_lo), .offset2 = IDENT(band_hi),
     .arg = "LO,HI", .help = "band for peaks, minima and coherence figures [Hz] (default 1,25)"},
    {0}};

static const cli_word WINDOW_AUTO[] = {{"auto", -1.0}, {NULL, 0}};
static const cli_word WINDOW_ALL[] = {{"all", 0.0}, {NULL, 0}};

/* Negative start and zero length are the settings' "auto" and "all". */
const cli_opt CLI_WINDOW[] = {
    {.kind = CLI_DOUBLE, .name = "window-start", .offset = IDENT(window_start), .arg = "S|auto",
     .words = WINDOW_AUTO, .check = CLI_MIN, .lo = 0.0,
     .help = "start of the analysis window in the recording's time (its t column, which may "
             "start anywhere; default auto: the most stable exciter frequency; the centre "
             "without exciter channels)"},
    {.kind = CLI_DOUBLE, .name = "window-length", .offset = IDENT(window_length),
     .arg = "S|all", .words = WINDOW_ALL, .check = CLI_MIN, .lo = 1e-6,
     .help = "length of the window (default 48; all: the whole recording)"},
    {0}};

int cli_window_in_file_time(const char *cmd, mrs_ident_settings *s, const mrs_recording *rec)
{
    const double t0 = mrs_recording_t0(rec);
    if (!(s->window_start >= 0.0) || t0 == 0.0)
        return 0;
    const double fs = mrs_recording_fs(rec);
    const double t1 = t0 + (double)mrs_recording_length(rec) / (fs > 0.0 ? fs : 1.0);
    if (s->window_start < t0)
        return cli_usage_error(cmd,
                               "--window-start %g: before the recording, whose time runs from "
                               "%.6g to %.6g s",
                               s->window_start, t0, t1);
    s->window_start -= t0;
    return 0;
}

/* ---- reading a recording (cli_recording) ----------------------------------- */

#define REC(f) offsetof(cli_recording, f)

static mrs_status call_delimiter(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    cli_recording *r = base;
    if (strcmp(arg, ",") == 0 || strcmp(arg, ";") == 0)
        r->io.delimiter = arg[0];
    else if (strcmp(arg, "tab") == 0 || strcmp(arg, "\t") == 0)
        r->io.delimiter = '\t';
    else {
        char l[64];
        return mrs_error_set(err, MRS_EINVAL, "%s: unknown delimiter '%s' (',', ';' or tab)",
                             cli_opt_label(o, l, sizeof l), arg);
    }
    return MRS_OK;
}

static mrs_status call_decimal(const cli_opt *o, const char *arg, void *base, mrs_error *err)
{
    cli_recording *r = base;
    if (strcmp(arg, ".") != 0 && strcmp(arg, ",") != 0) {
        char l[64];
        return mrs_error_set(err, MRS_EINVAL, "%s: unknown decimal mark '%s' ('.' or ',')",
                             cli_opt_label(o, l, sizeof l), arg);
    }
    r->io.decimal = arg[0];
    return MRS_OK;
}

_Static_assert(sizeof(mrs_missing_policy) == sizeof(int), "enum size");
static const cli_word MISSING_WORDS[] = {{"refuse", MRS_MISSING_REFUSE},
                                         {"drop", MRS_MISSING_DROP},
                                         {"interpolate", MRS_MISSING_INTERPOLATE},
                                         {NULL, 0}};

/* The caller's sample rate: 0 stands for "not given". */
const cli_opt CLI_RECORDING[] = {
    {.kind = CLI_REPEAT, .name = "map", .offset = REC(maps), .offset2 = REC(n_maps), .max = 64,
     .arg = "TO=FROM[,...]",
     .help = "rename file channels onto the names above (repeatable); t=NAME names the time "
             "column, t=none uses none (the file's stated fs, or --fs, gives the rate)"},
    {.kind = CLI_STRING, .name = "map-file", .offset = REC(map_file), .arg = "FILE",
     .help = "the same from a file of 'TO = FROM' lines"},
    {.kind = CLI_DOUBLE, .name = "fs", .offset = REC(io.fs), .arg = "HZ", .check = CLI_MIN,
     .lo = 1e-6, .help = "sample rate, when the file does not state it"},
    {.kind = CLI_STRING, .name = "units", .offset = REC(io.units), .arg = "CH=UNIT[,...]",
     .help = "units of channels whose header states none or a wrong one (file names, before "
             "--map); known units are converted to SI (N, kN, daN; m, cm, mm, um; m/s^2, g, "
             "mg; A, mA; s, ms; Hz)"},
    {.kind = CLI_FLAG, .name = "keep-units", .offset = REC(io.keep_units), .ival = 1,
     .help = "do not convert units to SI (default: convert, and record each conversion)"},
    {.kind = CLI_CALL, .name = "delimiter", .arg = ",|;|tab", .call = call_delimiter,
     .help = "CSV: field delimiter (default: detected on the header line)"},
    {.kind = CLI_CALL, .name = "decimal", .arg = ".|,", .call = call_decimal,
     .help = "CSV: decimal mark (default '.'; ',' detected with ';' or tab delimiters)"},
    {.kind = CLI_CHOICE, .name = "nan", .offset = REC(io.missing), .arg = "refuse|drop|interpolate",
     .words = MISSING_WORDS,
     .help = "missing samples (empty cells, NaN): refuse (default, naming the first), drop "
             "the rows at the ends, or also interpolate inside linearly (counts reported)"},
    {.kind = CLI_FLAG, .name = "split-matrix", .offset = REC(io.split_matrix), .ival = 1,
     .help = "MAT: split a matrix variable into channels NAME_1, NAME_2, ... (default: refuse)"},
    {0}};

void cli_recording_default(cli_recording *r)
{
    memset(r, 0, sizeof *r);
    mrs_io_options_default(&r->io);
    /* files are mapped, not copied (mrs_io_options.no_map); one that may be
     * truncated while mrsusp reads it is read with MRSUSP_NO_MMAP=1 */
    const char *e = getenv("MRSUSP_NO_MMAP");
    r->io.no_map = e && e[0] && strcmp(e, "0") != 0;
}

/* One item of a `to=from[,...]` list at @p p: the trimmed names (*to NULL
 * when the item has no '='). Returns the next item, NULL after the last. */
static const char *map_next(const char *p, const char **to, size_t *nt, const char **from,
                            size_t *nf)
{
    const char *c = strchr(p, ',');
    const char *end = c ? c : p + strlen(p);
    const char *eq = memchr(p, '=', (size_t)(end - p));
    *to = NULL;
    *nt = *nf = 0;
    if (eq) {
        const char *a = p, *b = eq, *f = eq + 1, *e = end;
        while (a < b && (*a == ' ' || *a == '\t'))
            a++;
        while (b > a && (b[-1] == ' ' || b[-1] == '\t'))
            b--;
        while (f < e && (*f == ' ' || *f == '\t'))
            f++;
        while (e > f && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r' || e[-1] == '\n'))
            e--;
        *to = a;
        *nt = (size_t)(b - a);
        *from = f;
        *nf = (size_t)(e - f);
    }
    return c ? c + 1 : NULL;
}

/* The FROM of item "@p to = FROM" in @p spec, into @p buf; NULL if none. */
static const char *map_lookup(const char *spec, const char *to, char *buf, size_t cap)
{
    const size_t n = strlen(to);
    for (const char *p = spec; p && *p;) {
        const char *t, *f;
        size_t nt, nf;
        p = map_next(p, &t, &nt, &f, &nf);
        if (t && nt == n && strncmp(t, to, n) == 0 && nf && nf < cap) {
            memcpy(buf, f, nf);
            buf[nf] = '\0';
            return buf;
        }
    }
    return NULL;
}

/* "t = Time" among the --map items (or the map file's lines): the reader
 * must know the time column before the rename, to take the rate from it. */
static const char *time_source(const char *spec, char *buf, size_t cap)
{
    return map_lookup(spec, "t", buf, cap);
}

static const char *time_source_file(const char *path, char *buf, size_t cap)
{
    FILE *f = path ? fopen(path, "r") : NULL;
    if (!f)
        return NULL; /* the map's own reader names the problem */
    char line[1024];
    const char *found = NULL;
    while (!found && fgets(line, sizeof line, f)) {
        char *hash = strchr(line, '#');
        if (hash)
            *hash = '\0';
        found = time_source(line, buf, cap);
    }
    fclose(f);
    return found;
}

void cli_recording_know_ident(cli_recording *r, const mrs_ident_settings *s)
{
    r->strict_map = 1;
    for (size_t b = 0; b < s->n_inputs && r->n_known < 32; b++)
        r->known[r->n_known++] = s->inputs[b];
    if (s->output && r->n_known < 32)
        r->known[r->n_known++] = s->output;
    for (size_t o = 0; o < s->n_outputs && r->n_known < 32; o++)
        r->known[r->n_known++] = s->outputs[o];
}

/* The file's name of channel @p to: FROM of a "to=FROM" --map item, else
 * @p to itself. */
static const char *file_name(const cli_recording *r, const char *to, char *buf, size_t cap)
{
    for (size_t k = 0; k < r->n_maps; k++)
        if (map_lookup(r->maps[k], to, buf, cap))
            return buf;
    return to;
}

static void need(cli_recording *r, size_t *used, const char *to)
{
    char buf[128];
    const char *name = file_name(r, to, buf, sizeof buf);
    const int w = snprintf(r->channels + *used, sizeof r->channels - *used, "%s%s",
                           *used ? "," : "", name);
    if (w > 0 && (size_t)w < sizeof r->channels - *used)
        *used += (size_t)w;
    else
        r->channels[0] = '\0', *used = sizeof r->channels; /* too many: read all */
}

void cli_recording_need_ident(cli_recording *r, const mrs_ident_settings *s)
{
    r->io.channels = NULL;
    if (r->map_file)
        return;
    size_t used = 0;
    const char *outs[MRS_IDENT_MAX_OUTPUTS];
    const size_t no = mrs_ident_settings_outputs(s, outs);
    for (size_t b = 0; b < s->n_inputs && used < sizeof r->channels; b++) {
        need(r, &used, s->inputs[b]);
        if (strncmp(s->inputs[b], "F_mr_", 5) == 0 && s->inputs[b][5]) {
            char n[64];
            snprintf(n, sizeof n, "F_sa_%s", s->inputs[b] + 5);
            need(r, &used, n);
            snprintf(n, sizeof n, "z_sa_%s", s->inputs[b] + 5);
            need(r, &used, n);
        }
    }
    for (size_t o = 0; o < no && used < sizeof r->channels; o++)
        need(r, &used, outs[o]);
    if (used < sizeof r->channels)
        need(r, &used, "f_exc_r");
    if (used < sizeof r->channels)
        need(r, &used, "f_exc_l");
    if (used < sizeof r->channels && r->channels[0])
        r->io.channels = r->channels;
}

int cli_channel_known(const char *name, const char *const *extra, size_t n_extra)
{
    if (strcmp(name, "t") == 0)
        return 1;
    for (size_t k = 0; mrs_sim_channel_name(k); k++)
        if (strcmp(name, mrs_sim_channel_name(k)) == 0)
            return 1;
    for (size_t k = 0; k < n_extra; k++)
        if (extra[k] && strcmp(name, extra[k]) == 0)
            return 1;
    return 0;
}

/* Every --map target is a channel name mrsusp knows (SPEC §11) or one the
 * command was told to use (--inputs, --outputs): a typo such as F_sa_rf
 * would otherwise rename a channel onto a name nothing reads. */
static mrs_status check_targets(const cli_recording *r, const char *spec, const char *where,
                                mrs_error *err)
{
    for (const char *p = spec; p && *p;) {
        const char *t, *f;
        size_t nt, nf;
        p = map_next(p, &t, &nt, &f, &nf);
        char to[128];
        const size_t len = nt < sizeof to - 1 ? nt : sizeof to - 1;
        if (!t || !len)
            continue;
        memcpy(to, t, len);
        to[len] = '\0';
        if (!cli_channel_known(to, r->known, r->n_known))
            return mrs_error_set(err, MRS_EINVAL,
                                 "%s: '%s' is not a channel mrsusp reads (the names of SPEC "
                                 "§11: t, i_fr, F_sa_fr, F_sa_fl, z_sa_fr, z_sa_fl, a_sf, "
                                 "f_exc_r, ...; or one named by --inputs/--outputs)",
                                 where, to);
    }
    return MRS_OK;
}

static mrs_status check_map_file_targets(const cli_recording *r, mrs_error *err)
{
    FILE *f = fopen(r->map_file, "r");
    if (!f)
        return MRS_OK; /* mrs_channel_map_load names the problem */
    char line[1024], where[600];
    size_t lineno = 0;
    mrs_status st = MRS_OK;
    while (!st && fgets(line, sizeof line, f)) {
        lineno++;
        char *hash = strchr(line, '#');
        if (hash)
            *hash = '\0';
        snprintf(where, sizeof where, "--map-file %s:%zu", r->map_file, lineno);
        st = check_targets(r, line, where, err);
    }
    fclose(f);
    return st;
}

mrs_status cli_recording_map(const cli_recording *r, mrs_channel_map **out, mrs_error *err)
{
    *out = NULL;
    if (!r->n_maps && !r->map_file)
        return MRS_OK;
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    mrs_channel_map *map = mrs_channel_map_create(err);
    mrs_status st = map ? MRS_OK : err->code;
    for (size_t k = 0; k < r->n_maps && !st; k++)
        st = mrs_channel_map_parse(map, r->maps[k], err);
    if (!st && r->map_file)
        st = mrs_channel_map_load(map, r->map_file, err);
    if (st)
        mrs_channel_map_destroy(map);
    else
        *out = map;
    return st;
}

mrs_status cli_recording_read(const cli_recording *r, const char *path, mrs_recording **out,
                              mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    *out = NULL;
    mrs_status st = MRS_OK;
    for (size_t k = 0; k < r->n_maps && !st && r->strict_map; k++)
        st = check_targets(r, r->maps[k], "--map", err);
    if (!st && r->map_file && r->strict_map)
        st = check_map_file_targets(r, err);
    if (st)
        return st;
    /* the CSV dialect's options on a MAT file would be ignored without a word */
    const char *ext = path ? strrchr(path, '.') : NULL;
    if (ext && strcasecmp(ext, ".mat") == 0 && (r->io.delimiter || r->io.decimal))
        return mrs_error_set(err, MRS_EINVAL, "%s is for CSV files; %s is a MAT file",
                             r->io.delimiter ? "--delimiter" : "--decimal", path);
    mrs_io_options io = r->io;
    char tbuf[128];
    for (size_t k = 0; k < r->n_maps && !io.time_channel; k++)
        io.time_channel = time_source(r->maps[k], tbuf, sizeof tbuf);
    if (!io.time_channel && r->map_file)
        io.time_channel = time_source_file(r->map_file, tbuf, sizeof tbuf);
    if (io.time_channel && !strcmp(io.time_channel, "none")) { /* --map t=none */
        io.time_channel = NULL;
        io.ignore_time = 1;
    }
    mrs_recording *rec = NULL;
    st = mrs_recording_read(path, &io, &rec, err);
    mrs_channel_map *map = NULL;
    if (!st)
        st = cli_recording_map(r, &map, err);
    if (!st && map)
        st = mrs_channel_map_apply(map, rec, err);
    mrs_channel_map_destroy(map);
    if (st)
        mrs_recording_destroy(rec);
    else
        *out = rec;
    return st;
}

void cli_recording_notes(const char *cmd, const mrs_recording *rec)
{
    /* What the reader did to the file's numbers, once per command. */
    char conv[512];
    size_t used = 0;
    conv[0] = '\0';
    size_t n_conv = 0;
    for (size_t k = 0; k < mrs_recording_meta_count(rec); k++) {
        const char *key = mrs_recording_meta_key(rec, k);
        if (strncmp(key, "unit_conversion_", 16) != 0)
            continue;
        n_conv++;
        int w = snprintf(conv + used, sizeof conv - used, "%s%s: %s", used ? "; " : "", key + 16,
                         mrs_recording_meta_value(rec, k));
        if (w > 0 && (size_t)w < sizeof conv - used)
            used += (size_t)w;
    }
    if (n_conv)
        cli_warn(cmd, "converted %zu channel(s) to SI units (%s; --keep-units keeps them)",
                 n_conv, conv);
    const size_t np = strlen(MRS_READ_NOTE_PREFIX);
    const char *src = mrs_recording_source(rec) ? mrs_recording_source(rec) : "recording";
    for (size_t k = 0; k < mrs_recording_meta_count(rec); k++)
        if (strncmp(mrs_recording_meta_key(rec, k), MRS_READ_NOTE_PREFIX, np) == 0)
            cli_warn(cmd, "%s: %s", src, mrs_recording_meta_value(rec, k));
    /* a simulated recording says which sensors clipped (simulate warned then;
     * whoever identifies it later should hear it too) */
    for (size_t s = 0; s < MRS_SENS_COUNT; s++) {
        char key[64];
        snprintf(key, sizeof key, "clipped_%s", mrs_sim_sensor_name(s));
        const char *v = mrs_recording_meta(rec, key);
        if (v && strcmp(v, "0") != 0)
            cli_warn(cmd, "%s: %s samples of sensor channel %s were clipped at its range in "
                     "the simulation",
                     src, v, mrs_sim_sensor_name(s));
    }
    const char *ds = mrs_recording_meta(rec, "missing_dropped_start");
    const char *de = mrs_recording_meta(rec, "missing_dropped_end");
    const char *ip = mrs_recording_meta(rec, "missing_interpolated");
    if ((ds && strcmp(ds, "0")) || (de && strcmp(de, "0")) || (ip && strcmp(ip, "0")))
        cli_warn(cmd,
                 "missing samples: dropped %s row(s) at the start and %s at the end, "
                 "interpolated %s sample(s) (longest run %s)",
                 ds ? ds : "0", de ? de : "0", ip ? ip : "0",
                 mrs_recording_meta(rec, "missing_longest_run")
                     ? mrs_recording_meta(rec, "missing_longest_run")
                     : "0");
}

/* ---- the model (cli_model_opts) --------------------------------------------- */

const cli_opt CLI_MODEL_ROWS[] = {
    {.kind = CLI_MODEL, .name = "params", .arg = "FILE", .ival = 1,
     .help = "load a parameter file on top of the values so far (see 'mrsusp params')"},
    {.kind = CLI_MODEL, .name = "set", .arg = "KEY=VALUE", .ival = 0,
     .help = "override a parameter (repeatable; files and overrides apply in command-line "
             "order)"},
    {0}};

/* ---- a result folder (cli_output) ------------------------------------------- */

#define OUT(f) offsetof(cli_output, f)

const cli_opt CLI_OUTPUT[] = {
    {.kind = CLI_STRING, .short_name = 'o', .offset = OUT(dir), .arg = "DIR", .required = 1,
     .help = "output folder (see below)"},
    {.kind = CLI_FLAG, .name = "no-figures", .offset = OUT(oo.figures), .ival = 0,
     .help = "skip the figures"},
    {.kind = CLI_FLAG, .name = "no-render", .offset = OUT(render), .ival = 0,
     .help = "write figure data and scripts, do not run gnuplot"},
    {.kind = CLI_FLAG, .name = "force", .offset = OUT(force), .ival = 1,
     .help = "replace DIR when it holds the results of an earlier run"},
    {.kind = CLI_UINT, .name = "render-timeout", .offset = OUT(render_timeout), .arg = "S",
     .check = CLI_MAX, .hi = MRS_PLOT_RENDER_TIMEOUT_MAX,
     .help = "stop gnuplot after S seconds on one figure (default 60; 0: no limit)"},
    {0}};

const char CLI_OUTPUT_NOTE[] =
    "DIR appears only when everything is written: a failed or interrupted run leaves "
    "nothing. An existing DIR is replaced only with --force, and only if mrsusp wrote it; an "
    "empty folder is fine. Figures (.png, .svg) are drawn after the numbers by gnuplot, "
    "several at a time, from their data (.csv) and scripts (.gp); when gnuplot is missing, "
    "fails, leaves an image unfinished or takes longer than --render-timeout on a figure (it "
    "is then killed), the numbers, data and scripts are kept, a figure not drawn has no "
    "image, one warning names --no-render, and the exit status stays 0.";

void cli_output_default(cli_output *o)
{
    memset(o, 0, sizeof *o);
    mrs_output_options_default(&o->oo);
    o->render = 1;
    o->render_timeout = MRS_PLOT_RENDER_TIMEOUT_DEFAULT;
}
