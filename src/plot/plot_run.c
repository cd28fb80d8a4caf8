/* Running gnuplot as a subprocess: posix_spawnp (no shell, fine under ASan,
 * unlike fork in a large address space), stdin from /dev/null so it can never
 * wait for a terminal, stdout+stderr into a pipe that we drain, so nothing
 * reaches the caller's terminal, in a process group of its own that a kill
 * takes down whole. The pieces (spawn, read, reap, kill) serve
 * both one figure at a time and many in parallel (plot_render.c). */
#define _GNU_SOURCE /* posix_spawn_file_actions_addchdir_np (glibc >= 2.29) */
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "plot_internal.h"

extern char **environ;

static int is_blank_line(const char *s, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (s[i] != ' ' && s[i] != '\t' && s[i] != '^' && s[i] != '\r')
            return 0;
    return 1;
}

/* The most telling line of gnuplot's output: its '"file" line N: message'
 * line if there is one, else a line mentioning an error, else the first
 * non-blank line. Copies at most cap-1 bytes into out. */
static void first_error_line(const char *buf, size_t len, char *out, size_t cap)
{
    const char *best = NULL, *err_line = NULL, *first = NULL;
    size_t best_n = 0, err_n = 0, first_n = 0;
    const char *p = buf, *end = buf + len;
    while (p < end && !best) {
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        size_t n = nl ? (size_t)(nl - p) : (size_t)(end - p);
        if (!is_blank_line(p, n)) {
            char tmp[256];
            size_t m = n < sizeof tmp - 1 ? n : sizeof tmp - 1;
            memcpy(tmp, p, m);
            tmp[m] = '\0';
            int dummy;
            char q;
            if (tmp[0] == '"' && strstr(tmp, "\" line ") &&
                sscanf(strstr(tmp, "\" line ") + 7, "%d%c", &dummy, &q) == 2 && q == ':') {
                best = p;
                best_n = n;
            } else if (!err_line && (strstr(tmp, "rror") || strstr(tmp, "annot "))) {
                err_line = p;
                err_n = n;
            } else if (!first) {
                first = p;
                first_n = n;
            }
        }
        p = nl ? nl + 1 : end;
    }
    if (!best) {
        best = err_line ? err_line : first;
        best_n = err_line ? err_n : first_n;
    }
    size_t k = 0;
    if (best) {
        /* Trim leading blanks and keep printable bytes only. */
        size_t i = 0;
        while (i < best_n && (best[i] == ' ' || best[i] == '\t'))
            i++;
        for (; i < best_n && k + 1 < cap; i++) {
            unsigned char c = (unsigned char)best[i];
            if (c >= 0x20 && c != 0x7f)
                out[k++] = (char)c;
        }
    }
    out[k] = '\0';
}

mrs_status mrs_plotp_spawn(plotp_proc *pr, char *const argv[], const char *dir, mrs_error *err)
{
    pr->pid = -1;
    pr->fd = -1;
    pr->status = 0;
    pr->len = 0;
    int fds[2];
    if (pipe(fds) != 0) {
        int e = errno;
        return mrs_error_set(err, MRS_EIO, "cannot run %s: pipe: %s", argv[0], strerror(e));
    }
    /* Our ends must not leak into other children of the process (figures
     * drawn in parallel each have their own pipe). */
    (void)fcntl(fds[0], F_SETFD, FD_CLOEXEC);
    (void)fcntl(fds[1], F_SETFD, FD_CLOEXEC);

    posix_spawn_file_actions_t fa;
    int rc = posix_spawn_file_actions_init(&fa);
    if (rc != 0) {
        close(fds[0]);
        close(fds[1]);
        return mrs_error_set(err, MRS_EIO, "cannot run %s: %s", argv[0], strerror(rc));
    }
    rc = posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    if (rc == 0)
        rc = posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
    if (rc == 0)
        rc = posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
    if (rc == 0 && dir)
        rc = posix_spawn_file_actions_addchdir_np(&fa, dir);
    /* Its own process group, so a time limit or a cancel kills whatever it
     * started too (a wrapper script's children): nothing is left running. */
    posix_spawnattr_t at;
    int have_at = 0;
    if (rc == 0) {
        rc = posix_spawnattr_init(&at);
        have_at = rc == 0;
    }
    if (rc == 0)
        rc = posix_spawnattr_setflags(&at, POSIX_SPAWN_SETPGROUP);
    if (rc == 0)
        rc = posix_spawnattr_setpgroup(&at, 0);
    pid_t pid = -1;
    if (rc == 0)
        rc = posix_spawnp(&pid, argv[0], &fa, &at, argv, environ);
    if (have_at)
        posix_spawnattr_destroy(&at);
    posix_spawn_file_actions_destroy(&fa);
    close(fds[1]);
    if (rc != 0) {
        close(fds[0]);
        if (rc == ENOENT)
            return mrs_error_set(err, MRS_EIO, "cannot run %s: not found%s", argv[0],
                                 strchr(argv[0], '/') ? "" : " in PATH");
        return mrs_error_set(err, MRS_EIO, "cannot run %s: %s", argv[0], strerror(rc));
    }
    pr->pid = pid;
    pr->fd = fds[0];
    return MRS_OK;
}

void mrs_plotp_read(plotp_proc *pr)
{
    if (pr->fd < 0)
        return;
    char chunk[1024];
    ssize_t r = read(pr->fd, chunk, sizeof chunk);
    if (r < 0 && errno == EINTR)
        return;
    if (r <= 0) {
        close(pr->fd);
        pr->fd = -1;
        return;
    }
    size_t take = (size_t)r;
    if (take > sizeof pr->out - pr->len)
        take = sizeof pr->out - pr->len;
    memcpy(pr->out + pr->len, chunk, take);
    pr->len += take;
}

int mrs_plotp_reap(plotp_proc *pr, int block)
{
    if (pr->pid < 0)
        return 1;
    pid_t w;
    do
        w = waitpid(pr->pid, &pr->status, block ? 0 : WNOHANG);
    while (w < 0 && errno == EINTR);
    if (w == 0)
        return 0;
    if (w < 0)
        pr->status = -1; /* ECHILD: nothing left to wait for */
    pr->pid = -1;
    return 1;
}

void mrs_plotp_kill(plotp_proc *pr)
{
    /* Only while it is not reaped: until then its pid (= the group's id)
     * cannot be reused. */
    if (pr->pid > 0) {
        (void)kill(-pr->pid, SIGKILL);
        (void)kill(pr->pid, SIGKILL);
    }
    if (pr->fd >= 0) {
        close(pr->fd);
        pr->fd = -1;
    }
    (void)mrs_plotp_reap(pr, 1);
}

mrs_status mrs_plotp_result(const plotp_proc *pr, const char *prog, mrs_error *err)
{
    const int status = pr->status;
    if (status == -1)
        return mrs_error_set(err, MRS_EIO, "%s: cannot get its exit status", prog);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0)
        return MRS_OK;
    char line[300];
    first_error_line(pr->out, pr->len, line, sizeof line);
    if (WIFSIGNALED(status))
        return mrs_error_set(err, MRS_EIO, "%s killed by signal %d%s%s", prog, WTERMSIG(status),
                             line[0] ? ": " : "", line);
    int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (code == 127 && !line[0])
        return mrs_error_set(err, MRS_EIO, "cannot run %s (exit status 127)", prog);
    return mrs_error_set(err, MRS_EIO, "%s failed (exit status %d)%s%s", prog, code,
                         line[0] ? ": " : "", line);
}

mrs_status mrs_plotp_run_program(char *const argv[], const char *dir, mrs_error *err)
{
    plotp_proc pr;
    mrs_status st = mrs_plotp_spawn(&pr, argv, dir, err);
    if (st != MRS_OK)
        return st;
    while (pr.fd >= 0)
        mrs_plotp_read(&pr);
    (void)mrs_plotp_reap(&pr, 1);
    return mrs_plotp_result(&pr, argv[0], err);
}
