# The body of a man page (roff, man macros) from one `mrsusp ... --help`
# text on standard input, so the pages say what --help says and cannot drift
# from it (man/gen_man.sh runs it at build time on the built binary).
#
# The --help layout (src/cli/options.c and the commands' own texts):
#   usage: mrsusp ...            SYNOPSIS (with its indented continuations)
#   text lines                   paragraphs
#   Title:                       a subsection (a one-line paragraph ending in ':')
#     -x, --opt ARG   help...    a tagged paragraph: the term, then the help,
#                                continued on the lines indented deeper
#     --long-option              a term alone, its help on the next lines
#     - item                     a bullet
#     text                       an indented paragraph (notes)
# Variables: section = the first section's title ("DESCRIPTION"); nested = 1
# for a subcommand inside a command's page (its usage then opens the caller's
# section instead of a SYNOPSIS of its own).
function esc(s) {
    gsub(/\\/, "\\e", s)
    if (s ~ /^[.']/) s = "\\&" s
    return s
}
function term(s,    out) {
    # Options in bold (with minus signs, not hyphens), placeholders as they are.
    s = esc(s)
    out = ""
    while (match(s, /(^|[ ,[|])--?[A-Za-z0-9][-A-Za-z0-9]*/)) {
        pre = substr(s, 1, RSTART - 1)
        opt = substr(s, RSTART, RLENGTH)
        lead = ""
        if (opt !~ /^-/) { lead = substr(opt, 1, 1); opt = substr(opt, 2) }
        gsub(/-/, "\\-", opt)
        out = out pre lead "\\fB" opt "\\fR"
        s = substr(s, RSTART + RLENGTH)
    }
    return out s
}
function flush_par() {
    if (par != "") { print ".PP"; print esc(par); par = "" }
}
function flush_item() {
    if (item_term != "" || item_text != "") {
        # Explicit indents: a bare .TP would take the last one given.
        if (item_bullet) { print ".IP \\(bu 3"; print esc(item_text) }
        else if (item_term == "") { print ".IP \"\" 7"; print esc(item_text) }
        else { print ".TP 7"; print term(item_term); if (item_text != "") print esc(item_text) }
    }
    item_term = ""; item_text = ""; item_bullet = 0
}
function flush() { flush_par(); flush_item() }
# A row "TERM  help"; some texts put two rows on one line ("--a X  help a
# --b Y  help b"): each becomes its own.
function row(l,    rest) {
    if (!match(l, /  +/)) { item_term = l; return }
    item_term = substr(l, 1, RSTART - 1); item_text = substr(l, RSTART + RLENGTH)
    while (match(item_text, /  +--?[A-Za-z]/)) {
        rest = substr(item_text, RSTART); sub(/^ +/, "", rest)
        item_text = substr(item_text, 1, RSTART - 1)
        flush_item()
        if (!match(rest, /  +/)) { item_term = rest; return }
        item_term = substr(rest, 1, RSTART - 1); item_text = substr(rest, RSTART + RLENGTH)
    }
}
function add(s, t) { return s == "" ? t : s " " t }
BEGIN { state = "start"; par = ""; item_term = ""; item_text = ""; item_bullet = 0; pending = "" }
{ sub(/\r$/, "") }
state == "start" && /^usage: / {
    print nested ? ".PP" : ".SH SYNOPSIS"; print ".nf"; l = $0; sub(/^usage: /, "", l); print term(l)
    state = "usage"; next
}
state == "usage" && /^ +[^ ]/ {
    # Continuations are aligned under the text after "usage: " (7 columns).
    l = $0; sub(/^       /, "", l); print term(l); next
}
state == "usage" { print ".fi"; if (!nested) print ".SH " section; state = "body" }
# A blank line ends what is open; a one-line paragraph ending in ':' that is
# followed by indented rows is a subsection title.
/^$/ {
    if (pending != "") { par = add(par, pending); pending = "" }
    flush(); next
}
/^[^ ]/ {
    if (pending != "") { par = add(par, pending); pending = "" }
    flush_item()
    if (par == "" && $0 ~ /:$/ && length($0) < 72) { pending = $0; next }
    par = add(par, $0); next
}
/^ +/ {
    if (pending != "") {
        flush_par(); t = pending; sub(/:$/, "", t); print ".SS " esc(t); pending = ""; title = t
    }
    flush_par()
    match($0, /^ +/); ind = RLENGTH; l = substr($0, ind + 1)
    if (ind > 2 && (item_term != "" || item_text != "")) { item_text = add(item_text, l); next }
    # A note goes on over several lines at the same indent.
    if (item_term == "" && !item_bullet && item_text != "" && l !~ /^-/ && l !~ /[^ ]  +[^ ]/) {
        item_text = add(item_text, l); next
    }
    flush_item()
    if (l ~ /^- /) { item_bullet = 1; item_text = substr(l, 3); next }
    # The command list aligns names in 10 columns: a 10-letter name is
    # followed by one blank only.
    if (title == "Commands" && match(l, / +/)) {
        item_term = substr(l, 1, RSTART - 1); item_text = substr(l, RSTART + RLENGTH); next
    }
    if (l ~ /^-/ || match(l, /[^ ]  +[^ ]/)) { row(l); next }
    item_text = l; next
}
END {
    if (state == "usage") print ".fi"
    if (pending != "") par = add(par, pending)
    flush()
}
