# The options of one `mrsusp ... --help` text on standard input, one per
# line: "OPTION<TAB>ARG" (ARG empty for an option without a value). Rows are
# the indented lines that start with an option ("  -o DIR   help",
# "  -h, --help", "  --no-fit, --no-load-study   ..."), and texts that put
# two rows on one line ("  --a X  help   --b Y  help") give both.
function term(t,    n, parts, i, w, k) {
    n = split(t, parts, /, /)
    for (i = 1; i <= n; i++) {
        k = split(parts[i], w, / +/)
        if (w[1] !~ /^--?[A-Za-z0-9]/) continue
        print w[1] "\t" (k > 1 ? w[2] : "")
    }
}
/^ +-/ {
    l = $0
    sub(/^ +/, "", l)
    while (l != "") {
        if (!match(l, /  +/)) { term(l); break }
        term(substr(l, 1, RSTART - 1))
        l = substr(l, RSTART + RLENGTH)
        # The help text, up to a second row on the same line.
        if (!match(l, /  +--?[A-Za-z]/)) break
        l = substr(l, RSTART); sub(/^ +/, "", l)
    }
}
