# The options of one `mrsusp ... --help` text on standard input, one per
# line: "OPTION<TAB>ARG" (ARG empty for an option without a value). Option
# rows are the indented lines that start with an option ("  -o DIR   help",
# "  -h, --help", "  --no-fit, --no-load-study   ..."); an option named
# further on such a line ("  --a X  help a   --b Y  help b", texts that put
# two rows on one line) is one too, its value the placeholder after it
# (upper case: "--duration S").
/^ +-/ {
    l = $0
    sub(/^ +/, "", l)
    first = 1
    while (match(l, /(^|[ ,])--?[A-Za-z][-A-Za-z0-9]*/)) {
        opt = substr(l, RSTART, RLENGTH)
        sub(/^[ ,]/, "", opt)
        rest = substr(l, RSTART + RLENGTH)
        arg = ""
        if (match(rest, /^ [^ ,]+/)) {
            w = substr(rest, 2, RLENGTH - 1)
            # In the row's own term (before the gap to its help) the next
            # word is the value; elsewhere only a placeholder is.
            if ((first && w !~ /^-/) || w ~ /^[A-Z][A-Z0-9_.,=|:\[\]-]*$/) arg = w
        }
        print opt "\t" arg
        # Past the term: the rest of the line is help text.
        if (first && match(rest, /  +/)) { first = 0 }
        else if (first && rest !~ /^ [^ ]+(, |$)/ && rest !~ /^, /) first = 0
        l = rest
    }
}
