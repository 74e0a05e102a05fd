/*
 * The host C suite: the shared checks (checks.c), then the cases monitor-c/tests/from_c.rs wrote
 * from the Rust monitor (random words with every step's kind, progress and rewards, and every
 * truncation and many corruptions of task files with the Rust loader's error), replayed through
 * the C API and compared exactly. Built with -std=c99 -Wall -Wextra -Werror and
 * -fsanitize=address,undefined by from_c.rs.
 *
 * Usage: test_host GOLDEN.wfa HOST.wfa CASES.txt
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "checks.h"
#include "tp2p_monitor.h"

static int failures;

static void report(const char *name, const char *failure) {
    if (failure)
        printf("test %s ... FAILED: %s\n", name, failure);
    else
        printf("test %s ... ok\n", name);
}

static void fail(long line, const char *what) {
    if (failures < 20) printf("cases line %ld: %s\n", line, what);
    failures++;
}

static uint8_t *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    uint8_t *bytes;
    long size;
    if (!f || fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(2);
    }
    bytes = malloc((size_t)size + 1);
    if (!bytes || fread(bytes, 1, (size_t)size, f) != (size_t)size) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(2);
    }
    fclose(f);
    *len = (size_t)size;
    return bytes;
}

/* The Rust loader's error (its Debug text, spaces removed) that each status stands for. */
static int status_is(tp2p_status st, const char *rust) {
    static const struct {
        tp2p_status st;
        const char *prefix;
    } names[] = {
        {TP2P_ERR_TRUNCATED, "Truncated"},
        {TP2P_ERR_BAD_MAGIC, "BadMagic"},
        {TP2P_ERR_UNSUPPORTED_VERSION, "UnsupportedVersion{"},
        {TP2P_ERR_UNSUPPORTED_KIND, "UnsupportedKind{"},
        {TP2P_ERR_MALFORMED, "Malformed"},
        {TP2P_ERR_TRAILING_BYTES, "TrailingBytes"},
        {TP2P_ERR_TOO_MANY_EVENTS, "TooManyEvents{"},
        {TP2P_ERR_SEQUENCE_TOO_LONG, "SequenceTooLong{"},
        {TP2P_ERR_LENGTH_MISMATCH, "LengthMismatch"},
        {TP2P_ERR_EMPTY_NAME, "EmptyName{"},
        {TP2P_ERR_DUPLICATE_NAME, "DuplicateName{"},
        {TP2P_ERR_BAD_PARAMS, "Invalid(Param("},
        {TP2P_ERR_INVALID_TASK, "Invalid("},
    };
    size_t i;
    for (i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (strncmp(rust, names[i].prefix, strlen(names[i].prefix)) == 0) {
            /* "Invalid(Param(" also starts with "Invalid(": the first match is the one. */
            return st == names[i].st;
        }
    }
    return 0;
}

static size_t unhex(const char *hex, uint8_t *out, size_t cap) {
    size_t n = 0;
    if (strcmp(hex, "-") == 0) return 0;
    while (hex[0] && hex[1] && n < cap) {
        unsigned v;
        if (sscanf(hex, "%2x", &v) != 1) break;
        out[n++] = (uint8_t)v;
        hex += 2;
    }
    return n;
}

/* L HEX Ok N N_EVENTS | L HEX Err RUSTERROR */
static void load_case(FILE *f, long line) {
    char hex[1024], outcome[16], a[128], b[32] = "";
    uint8_t bytes[512];
    size_t len;
    tp2p_task task;
    tp2p_status st;
    if (fscanf(f, "%1023s %15s %127s", hex, outcome, a) != 3) {
        fail(line, "bad L line");
        return;
    }
    if (strcmp(outcome, "Ok") == 0 && fscanf(f, "%31s", b) != 1) fail(line, "bad Ok");
    len = unhex(hex, bytes, sizeof bytes);
    /* A copy of exactly `len` bytes, so that AddressSanitizer sees any read past the end. */
    {
        uint8_t *exact = malloc(len ? len : 1);
        memcpy(exact, bytes, len);
        st = tp2p_task_load(&task, exact, len);
        if (strcmp(outcome, "Ok") == 0) {
            if (st != TP2P_OK)
                fail(line, "the Rust loader accepted it, the C one did not");
            else if (tp2p_task_len(&task) != atoi(a) || tp2p_task_n_events(&task) != atoi(b))
                fail(line, "sizes differ");
        } else if (!status_is(st, a)) {
            fail(line, "different load error");
        }
        free(exact);
    }
}

/* The shaping term's bits, or "-". */
static int same_bits(double x, const char *want) {
    unsigned long long bits, w;
    memcpy(&bits, &x, sizeof bits);
    if (sscanf(want, "%llx", &w) != 1) return 0;
    return bits == w;
}

static const tp2p_task *task_for(const char *which, const tp2p_task *golden, const tp2p_task *host) {
    return strcmp(which, "golden") == 0 ? golden : host;
}

/* S ID END KIND FROM TO PAPER POTENTIAL, as the Rust monitor and shapers did it. */
static void step_case(FILE *f, long line, tp2p_monitor *m, const tp2p_shaper sh[2]) {
    char end[16], kind[16], from[8], to[8], paper[24], potential[24];
    unsigned id;
    tp2p_step s = {TP2P_STEP_EPSILON, 999, 999};
    tp2p_status st;
    tp2p_episode_end e;
    if (fscanf(f, "%u %15s %15s %7s %7s %23s %23s", &id, end, kind, from, to, paper, potential) !=
        7) {
        fail(line, "bad S line");
        return;
    }
    e = strcmp(end, "Terminated") == 0   ? TP2P_EPISODE_TERMINATED
        : strcmp(end, "Truncated") == 0  ? TP2P_EPISODE_TRUNCATED
                                         : TP2P_EPISODE_RUNNING;
    st = tp2p_monitor_step(m, (uint16_t)id, &s);
    if (strcmp(kind, "UnknownEvent") == 0) {
        if (st != TP2P_ERR_UNKNOWN_EVENT || s.from != 999) fail(line, "expected UNKNOWN_EVENT");
        return;
    }
    if (st != TP2P_OK) {
        fail(line, "step refused");
        return;
    }
    if ((strcmp(kind, "Advanced") == 0) != (s.kind == TP2P_STEP_ADVANCED) ||
        (strcmp(kind, "Deviated") == 0) != (s.kind == TP2P_STEP_DEVIATED) ||
        (strcmp(kind, "Epsilon") == 0) != (s.kind == TP2P_STEP_EPSILON))
        fail(line, "kind differs");
    if (s.from != atoi(from) || s.to != atoi(to)) fail(line, "progress differs");
    if (!same_bits(tp2p_shaper_reward(&sh[0], 0.0, &s, tp2p_monitor_len(m), e).shaping, paper))
        fail(line, "paper shaping differs");
    if (!same_bits(tp2p_shaper_reward(&sh[1], 0.0, &s, tp2p_monitor_len(m), e).shaping,
                   potential))
        fail(line, "potential shaping differs");
}

/* E PROGRESS DEVIATIONS SCORE LOG_SCORE DONE EXPECTED */
static void end_case(FILE *f, long line, const tp2p_monitor *m) {
    unsigned progress, done, expected;
    unsigned long long deviations;
    char score[24], log_score[24];
    if (fscanf(f, "%u %llu %23s %23s %u %u", &progress, &deviations, score, log_score, &done,
               &expected) != 6) {
        fail(line, "bad E line");
        return;
    }
    if (tp2p_monitor_progress(m) != progress || tp2p_monitor_deviations(m) != deviations)
        fail(line, "state differs");
    if (!same_bits(tp2p_monitor_score(m), score)) fail(line, "score differs");
    if (!same_bits(tp2p_monitor_log_score(m), log_score)) fail(line, "log score differs");
    if (tp2p_monitor_done(m) != (done == 1) || tp2p_monitor_expected(m) != expected)
        fail(line, "done or expected differs");
}

static long replay(const char *path, const tp2p_task *golden, const tp2p_task *host) {
    FILE *f = fopen(path, "r");
    char tag[8], which[16];
    long line = 0, words = 0, loads = 0;
    tp2p_monitor m;
    tp2p_shaper sh[2];
    if (!f) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(2);
    }
    if (tp2p_shaper_paper(&sh[0], 1.0, 0.1) != TP2P_OK ||
        tp2p_shaper_potential(&sh[1], 0.99, 3.0) != TP2P_OK)
        fail(0, "shapers");
    while (fscanf(f, "%7s", tag) == 1) {
        line++;
        if (strcmp(tag, "L") == 0) {
            load_case(f, line);
            loads++;
        } else if (strcmp(tag, "W") == 0) {
            if (fscanf(f, "%15s", which) != 1 ||
                tp2p_monitor_init(&m, task_for(which, golden, host)) != TP2P_OK)
                fail(line, "bad W line");
            words++;
        } else if (strcmp(tag, "S") == 0) {
            step_case(f, line, &m, sh);
        } else if (strcmp(tag, "E") == 0) {
            end_case(f, line, &m);
        } else {
            fail(line, "unknown tag");
            break;
        }
    }
    fclose(f);
    printf("replayed %ld words and %ld task files from the Rust monitor\n", words, loads);
    return words + loads;
}

int main(int argc, char **argv) {
    checks_inputs in;
    tp2p_task golden, host;
    int failed;
    long cases;
    if (argc != 4) {
        fprintf(stderr, "usage: %s GOLDEN.wfa HOST.wfa CASES.txt\n", argv[0]);
        return 2;
    }
    in.golden = read_file(argv[1], &in.golden_len);
    in.host = read_file(argv[2], &in.host_len);
    failed = checks_run(&in, report);
    if (tp2p_task_load(&golden, in.golden, in.golden_len) != TP2P_OK ||
        tp2p_task_load(&host, in.host, in.host_len) != TP2P_OK) {
        printf("the task files do not load\n");
        return 1;
    }
    cases = replay(argv[3], &golden, &host);
    printf("test cross_check_with_rust_monitor ... %s\n", failures ? "FAILED" : "ok");
    failed += failures != 0 || cases < 100;
    printf("c-suite: %d passed, %d failed\n", checks_count() + 1 - failed, failed);
    free((void *)in.golden);
    free((void *)in.host);
    return failed ? 1 : 0;
}
