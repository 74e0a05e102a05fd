/*
 * The C API's checks, shared by the host suite and the Cortex-M firmware (see checks.h).
 * References are independent of the library: the paper's numbers (Example 2, p = 1.25,
 * c = 0.75), a dense matrix implementation of Def. 4.3 written here, and byte-level edits of the
 * golden file whose expected error is the format's (docs/format.md).
 */
#include "checks.h"

#include <math.h>
#include <string.h>

#include "tp2p_monitor.h"

#define CHECK(cond, what)                                                                          \
    do {                                                                                           \
        if (!(cond)) return (what);                                                                \
    } while (0)

typedef const char *(*check_fn)(const checks_inputs *in);

static const uint16_t EPS = TP2P_EPSILON;

static int close_to(double a, double b) {
    double scale = fabs(a) > 1.0 ? fabs(a) : 1.0;
    return fabs(a - b) <= 1e-12 * scale;
}

/* ---- a dense reference of Def. 4.3: t' = t T_sigma (row vector), f = t 1 ---- */

#define DENSE_MAX 9

typedef struct {
    int n; /* |sigma_max|; states 0..n */
    uint16_t seq[DENSE_MAX];
    double p, c;
    double t[DENSE_MAX + 1];
} dense;

static void dense_start(dense *d) {
    int i;
    for (i = 0; i <= d->n; i++) d->t[i] = 0.0;
    d->t[0] = 1.0;
}

/* T_sigma = c I + sum_{i: s_i = sigma} (p e_i e_{i+1}^T - c e_i e_i^T); T_eps = I. */
static void dense_step(dense *d, uint16_t e) {
    double next[DENSE_MAX + 1];
    int i, j;
    if (e == EPS) return;
    for (j = 0; j <= d->n; j++) next[j] = 0.0;
    for (i = 0; i <= d->n; i++) {
        for (j = 0; j <= d->n; j++) {
            double w = 0.0;
            int match = i < d->n && d->seq[i] == e;
            if (j == i && !match) w = d->c;
            if (j == i + 1 && match) w = d->p;
            next[j] += d->t[i] * w;
        }
    }
    for (j = 0; j <= d->n; j++) d->t[j] = next[j];
}

static double dense_score(const dense *d) {
    double f = 0.0;
    int i;
    for (i = 0; i <= d->n; i++) f += d->t[i];
    return f;
}

/* The progress the dense state is at (its one non-zero entry). */
static int dense_progress(const dense *d) {
    int i;
    for (i = 0; i <= d->n; i++)
        if (d->t[i] != 0.0) return i;
    return -1;
}

/* ---- helpers ---- */

static const char *load(tp2p_task *task, const uint8_t *bytes, size_t len) {
    CHECK(tp2p_task_load(task, bytes, len) == TP2P_OK, "task file did not load");
    return NULL;
}

static uint16_t id_of(const tp2p_task *task, const char *name) {
    uint16_t id = EPS;
    if (tp2p_task_event(task, name, strlen(name), &id) != TP2P_OK) return 0xFFFEu;
    return id;
}

static double run_score(tp2p_monitor *m, const uint16_t *word, int len) {
    tp2p_step s;
    int i;
    tp2p_monitor_reset(m);
    for (i = 0; i < len; i++)
        if (tp2p_monitor_step(m, word[i], &s) != TP2P_OK) return -1.0;
    return tp2p_monitor_score(m);
}

/* ---- Example 2 ---- */

static const char *example2_scores(const checks_inputs *in) {
    tp2p_task task;
    tp2p_monitor m;
    const char *err = load(&task, in->golden, in->golden_len);
    uint16_t pb, od;
    if (err) return err;
    pb = id_of(&task, "pickup_box");
    od = id_of(&task, "open_door");
    CHECK(pb == 0 && od == 1, "pickup_box = 0, open_door = 1");
    CHECK(tp2p_task_len(&task) == 2 && tp2p_task_n_events(&task) == 2, "n = 2, 2 events");
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "monitor_init");
    CHECK(tp2p_monitor_len(&m) == 2 && tp2p_monitor_expected(&m) == pb, "len, expected");
    {
        const uint16_t sigma_max[] = {0, 1};
        const uint16_t word[] = {0, 0, 1};
        const uint16_t with_eps[] = {EPS, 0, EPS, 0, EPS, 1, EPS};
        CHECK(run_score(&m, sigma_max, 2) == 1.5625, "f(sigma_max) = 1.5625");
        CHECK(tp2p_monitor_done(&m) && tp2p_monitor_expected(&m) == EPS, "done after sigma_max");
        CHECK(run_score(&m, word, 3) == 1.171875, "f(pickup_box pickup_box open_door) = 1.171875");
        CHECK(close_to(tp2p_monitor_log_score(&m), log(1.171875)), "log f = ln 1.171875");
        CHECK(tp2p_monitor_deviations(&m) == 1 && tp2p_monitor_progress(&m) == 2, "k = 2, m = 1");
        CHECK(run_score(&m, with_eps, 7) == 1.171875, "eps changes nothing");
        CHECK(run_score(&m, word, 0) == 1.0, "f(empty word) = 1");
    }
    return NULL;
}

static const char *example2_steps(const checks_inputs *in) {
    static const uint16_t word[] = {0, 0, 0xFFFFu, 1, 1};
    static const uint8_t kind[] = {TP2P_STEP_ADVANCED, TP2P_STEP_DEVIATED, TP2P_STEP_EPSILON,
                                   TP2P_STEP_ADVANCED, TP2P_STEP_DEVIATED};
    static const uint16_t from[] = {0, 1, 1, 1, 2};
    static const uint16_t to[] = {1, 1, 1, 2, 2};
    tp2p_task task;
    tp2p_monitor m;
    tp2p_step s;
    int i;
    const char *err = load(&task, in->golden, in->golden_len);
    if (err) return err;
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "monitor_init");
    for (i = 0; i < 5; i++) {
        CHECK(tp2p_monitor_step(&m, word[i], &s) == TP2P_OK, "step");
        CHECK(s.kind == kind[i] && s.from == from[i] && s.to == to[i], "kind, from, to");
    }
    CHECK(tp2p_monitor_deviations(&m) == 2, "two deviations (one after completion)");
    tp2p_monitor_reset(&m);
    CHECK(tp2p_monitor_progress(&m) == 0 && tp2p_monitor_deviations(&m) == 0, "reset");
    CHECK(!tp2p_monitor_done(&m) && tp2p_monitor_score(&m) == 1.0, "reset: score 1");
    return NULL;
}

/* Every word of length <= depth over `alphabet`: monitor == dense reference (exactly), and
 * Lemma 4.4: f(w) <= p^n, with equality exactly for sigma_max (eps removed). */
static const char *all_words(tp2p_monitor *m, dense *d, const uint16_t *alphabet, int k,
                             int depth, long *walked) {
    uint16_t word[8];
    int digits[8];
    int len, i;
    double max_score = pow(d->p, d->n);
    for (len = 0; len <= depth; len++) {
        for (i = 0; i < len; i++) digits[i] = 0;
        for (;;) {
            int advanced = 0, progress_ok = 1;
            double f;
            tp2p_step s;
            tp2p_monitor_reset(m);
            dense_start(d);
            for (i = 0; i < len; i++) {
                word[i] = alphabet[digits[i]];
                if (tp2p_monitor_step(m, word[i], &s) != TP2P_OK) return "step refused a known id";
                dense_step(d, word[i]);
                advanced += s.kind == TP2P_STEP_ADVANCED;
                progress_ok &= s.to == (uint16_t)dense_progress(d);
            }
            f = tp2p_monitor_score(m);
            CHECK(progress_ok && advanced == tp2p_monitor_progress(m), "progress = dense state");
            CHECK(f == dense_score(d), "compiled score = dense score");
            CHECK(f <= max_score, "Lemma 4.4: f(w) <= p^n");
            CHECK((f == max_score) == (tp2p_monitor_done(m) && tp2p_monitor_deviations(m) == 0),
                  "Lemma 4.4: f(w) = p^n only for sigma_max");
            (*walked)++;
            for (i = 0; i < len && ++digits[i] == k; i++) digits[i] = 0;
            if (i == len) break;
        }
    }
    return NULL;
}

static const char *example2_all_words(const checks_inputs *in) {
    static const uint16_t alphabet[] = {0, 1, 0xFFFFu};
    tp2p_task task;
    tp2p_monitor m;
    dense d = {2, {0, 1}, 1.25, 0.75, {0}};
    long walked = 0;
    const char *err = load(&task, in->golden, in->golden_len);
    if (err) return err;
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "monitor_init");
    err = all_words(&m, &d, alphabet, 3, 8, &walked);
    if (err) return err;
    CHECK(walked == 9841, "walked all 9,841 words");
    return NULL;
}

/* ---- the file the host compiled ---- */

static const char *const HOST_NAMES[7] = {"pickup_key", "open_door",   "close_door", "drop_key",
                                          "pickup_box", "pickup_ball", "drop_box"};

static const char *host_ids(const tp2p_task *task, uint16_t ids[7]) {
    int i;
    for (i = 0; i < 7; i++) {
        const char *name;
        size_t len;
        ids[i] = id_of(task, HOST_NAMES[i]);
        CHECK(ids[i] < 7, "host file lacks an event name");
        CHECK(tp2p_task_name(task, ids[i], &name, &len) == TP2P_OK, "task_name");
        CHECK(len == strlen(HOST_NAMES[i]) && memcmp(name, HOST_NAMES[i], len) == 0, "id -> name");
    }
    return NULL;
}

static const char *host_file_loads(const checks_inputs *in) {
    tp2p_task task;
    tp2p_monitor m;
    uint16_t ids[7], word[8];
    int i;
    const char *err = load(&task, in->host, in->host_len);
    if (err) return err;
    CHECK(tp2p_task_n_events(&task) == 7 && tp2p_task_len(&task) == 5, "7 events, n = 5");
    err = host_ids(&task, ids);
    if (err) return err;
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "monitor_init");
    for (i = 0; i < 5; i++) {
        CHECK(tp2p_monitor_expected(&m) == ids[i], "sigma_max in order");
        word[0] = ids[i];
        if (tp2p_monitor_step(&m, word[0], &(tp2p_step){0, 0, 0}) != TP2P_OK) return "step";
    }
    CHECK(tp2p_monitor_score(&m) == 7.59375, "f(sigma_max) = 1.5^5");
    /* 5 advances and 3 deviations: 1.5^5 * 0.5^3. */
    word[0] = ids[0], word[1] = ids[5], word[2] = ids[1], word[3] = ids[2];
    word[4] = ids[6], word[5] = ids[3], word[6] = ids[4], word[7] = ids[4];
    CHECK(run_score(&m, word, 8) == 7.59375 * 0.125, "f = 1.5^5 * 0.5^3");
    return NULL;
}

static const char *host_all_words(const checks_inputs *in) {
    tp2p_task task;
    tp2p_monitor m;
    uint16_t alphabet[8];
    dense d = {5, {0}, 1.5, 0.5, {0}};
    long walked = 0;
    int i;
    const char *err = load(&task, in->host, in->host_len);
    if (err) return err;
    err = host_ids(&task, alphabet);
    if (err) return err;
    alphabet[7] = EPS;
    for (i = 0; i < 5; i++) d.seq[i] = alphabet[i];
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "monitor_init");
    err = all_words(&m, &d, alphabet, 8, 5, &walked);
    if (err) return err;
    CHECK(walked == 37449, "walked all 37,449 words");
    return NULL;
}

/* ---- corrupted files ---- */

typedef struct {
    uint8_t bytes[96];
    size_t len;
} buf;

static buf copy(const checks_inputs *in) {
    buf b;
    b.len = in->golden_len < sizeof b.bytes ? in->golden_len : sizeof b.bytes;
    memcpy(b.bytes, in->golden, b.len);
    return b;
}

static buf set(buf b, size_t at, uint8_t v) {
    if (at < b.len) b.bytes[at] = v;
    return b;
}

/* Replaces bytes [start, end) with `with`. */
static buf splice(buf b, size_t start, size_t end, const char *with, size_t with_len) {
    buf out;
    size_t tail = b.len > end ? b.len - end : 0;
    if (start > b.len || start + with_len + tail > sizeof out.bytes) return b;
    memcpy(out.bytes, b.bytes, start);
    memcpy(out.bytes + start, with, with_len);
    memcpy(out.bytes + start + with_len, b.bytes + end, tail);
    out.len = start + with_len + tail;
    return out;
}

static tp2p_status load_buf(const buf *b) {
    tp2p_task task;
    tp2p_status st = tp2p_task_load(&task, b->bytes, b->len);
    /* A failed load leaves the task unloaded, whatever was there before. */
    if (st != TP2P_OK && tp2p_task_len(&task) != 0) return (tp2p_status)-1;
    return st;
}

static const char *corrupted_each_error(const checks_inputs *in) {
    buf g = copy(in);
    struct {
        buf b;
        tp2p_status want;
        const char *what;
    } cases[21];
    int n = 0, i;
    CHECK(in->golden_len == 49, "golden file is 49 bytes");
#define CASE(b_, want_, what_) (cases[n].b = (b_), cases[n].want = (want_), cases[n++].what = (what_))
    CASE(set(g, 0, 'X'), TP2P_ERR_BAD_MAGIC, "bad magic");
    CASE(splice(g, 2, 49, "", 0), TP2P_ERR_TRUNCATED, "2 bytes");
    CASE(splice(g, 0, 49, "PNG\x89", 4), TP2P_ERR_BAD_MAGIC, "PNG");
    CASE(splice(g, 0, 49, "", 0), TP2P_ERR_TRUNCATED, "empty");
    CASE(set(g, 4, 2), TP2P_ERR_UNSUPPORTED_VERSION, "version 2");
    CASE(set(g, 5, 7), TP2P_ERR_UNSUPPORTED_KIND, "kind 7");
    CASE(splice(g, 30, 49, "", 0), TP2P_ERR_TRUNCATED, "cut at 30");
    CASE(splice(g, 49, 49, "\0", 1), TP2P_ERR_TRAILING_BYTES, "trailing byte");
    CASE(set(g, 7, 3), TP2P_ERR_LENGTH_MISMATCH, "header |sigma_max| = 3");
    CASE(set(g, 6, 1), TP2P_ERR_LENGTH_MISMATCH, "header 1 name");
    CASE(set(g, 6, 65), TP2P_ERR_TOO_MANY_EVENTS, "65 events > TP2P_MAX_EVENTS");
    CASE(set(g, 7, 65), TP2P_ERR_SEQUENCE_TOO_LONG, "|sigma_max| 65 > TP2P_MAX_SEQUENCE");
    CASE(set(g, 14, 0xF0), TP2P_ERR_BAD_PARAMS, "p = 1.0");
    CASE(splice(g, 22, 24, "\xF8\x3F", 2), TP2P_ERR_BAD_PARAMS, "c = 1.5");
    CASE(splice(g, 14, 16, "\xF8\x7F", 2), TP2P_ERR_BAD_PARAMS, "p = NaN");
    CASE(set(g, 48, 2), TP2P_ERR_INVALID_TASK, "id 2 not in the vocabulary");
    CASE(splice(g, 36, 46, "\x0Apickup_box", 11), TP2P_ERR_DUPLICATE_NAME, "duplicate name");
    CASE(set(g, 26, 0xFF), TP2P_ERR_MALFORMED, "invalid UTF-8");
    CASE(splice(g, 36, 46, "\0", 1), TP2P_ERR_EMPTY_NAME, "empty name");
    CASE(splice(g, 4, 5, "\xFF\xFF\xFF\xFF", 4), TP2P_ERR_MALFORMED, "overlong varint");
    CASE(set(g, 8, 0x01), TP2P_OK, "a low mantissa bit of p still loads");
#undef CASE
    for (i = 0; i < n; i++) CHECK(load_buf(&cases[i].b) == cases[i].want, cases[i].what);
    CHECK(load_buf(&g) == TP2P_OK, "the unedited copy loads");
    return NULL;
}

/* A task that loaded is a working task: it scores its sigma_max at p^n. */
static const char *works(const tp2p_task *task) {
    tp2p_monitor m;
    tp2p_step s;
    uint16_t i, n = tp2p_task_len(task), k = tp2p_task_n_events(task);
    CHECK(n >= 1 && n <= TP2P_MAX_SEQUENCE && k >= 1 && k <= TP2P_MAX_EVENTS, "sizes in range");
    CHECK(tp2p_monitor_init(&m, task) == TP2P_OK, "monitor_init on a loaded task");
    for (i = 0; i < n; i++) {
        CHECK(tp2p_monitor_step(&m, tp2p_monitor_expected(&m), &s) == TP2P_OK, "expected event");
        CHECK(s.kind == TP2P_STEP_ADVANCED, "the expected event advances");
    }
    CHECK(tp2p_monitor_done(&m) && tp2p_monitor_deviations(&m) == 0, "done, no deviation");
    CHECK(tp2p_monitor_step(&m, k, &s) == TP2P_ERR_UNKNOWN_EVENT, "id n_events unknown");
    return NULL;
}

static const char *truncations(const checks_inputs *in) {
    const uint8_t *files[2];
    size_t lens[2], len;
    int f;
    files[0] = in->golden, lens[0] = in->golden_len;
    files[1] = in->host, lens[1] = in->host_len;
    for (f = 0; f < 2; f++) {
        for (len = 0; len < lens[f]; len++) {
            tp2p_task task;
            tp2p_monitor m;
            CHECK(tp2p_task_load(&task, files[f], len) == TP2P_ERR_TRUNCATED,
                  "every strict prefix is truncated");
            CHECK(tp2p_task_len(&task) == 0, "a failed load leaves the task unloaded");
            CHECK(tp2p_monitor_init(&m, &task) == TP2P_ERR_NOT_LOADED, "init on a failed load");
        }
    }
    return NULL;
}

static const char *corrupted_never_crash(const checks_inputs *in) {
    static const uint8_t flips[] = {0x01, 0x02, 0x10, 0x80, 0xFF};
    size_t at, x;
    long loaded = 0;
    for (at = 0; at < in->golden_len; at++) {
        for (x = 0; x < sizeof flips; x++) {
            buf b = set(copy(in), at, (uint8_t)(in->golden[at] ^ flips[x]));
            tp2p_task task;
            tp2p_status st = tp2p_task_load(&task, b.bytes, b.len);
            CHECK(st <= TP2P_ERR_BAD_SCALE, "a known status");
            CHECK(st != TP2P_ERR_NULL && st != TP2P_ERR_NOT_LOADED, "a file error");
            if (st == TP2P_OK) {
                const char *err = works(&task);
                if (err) return err;
                loaded++;
            }
        }
    }
    CHECK(loaded > 0, "some single-byte edits still load");
    return NULL;
}

/* ---- events outside the vocabulary ---- */

static const char *other_is_off_task(const checks_inputs *in) {
    tp2p_task task;
    tp2p_monitor m;
    tp2p_step s;
    int k;
    const char *err = load(&task, in->golden, in->golden_len);
    if (err) return err;
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "monitor_init");
    for (k = 0; k <= 2; k++) {
        uint64_t before = tp2p_monitor_deviations(&m);
        double score = tp2p_monitor_score(&m);
        CHECK(tp2p_monitor_step(&m, TP2P_OTHER, &s) == TP2P_OK, "TP2P_OTHER is accepted");
        CHECK(s.kind == TP2P_STEP_DEVIATED && s.from == k && s.to == k, "TP2P_OTHER deviates");
        CHECK(tp2p_monitor_deviations(&m) == before + 1, "and counts as off-task");
        CHECK(tp2p_monitor_score(&m) == score * 0.75, "the score falls by c");
        if (k < 2) CHECK(tp2p_monitor_step(&m, (uint16_t)k, &s) == TP2P_OK, "advance");
    }
    return NULL;
}

static const char *resolve_names(const checks_inputs *in) {
    tp2p_task task;
    uint16_t id = 7;
    const char *err = load(&task, in->golden, in->golden_len);
    if (err) return err;
    CHECK(tp2p_task_resolve(&task, "open_door", 9, TP2P_UNKNOWN_ERROR, &id) == TP2P_OK && id == 1,
          "a known name is its id under every rule");
    CHECK(tp2p_task_resolve(&task, "wave", 4, TP2P_UNKNOWN_OFF_TASK, &id) == TP2P_OK &&
              id == TP2P_OTHER,
          "off-task: TP2P_OTHER");
    CHECK(tp2p_task_resolve(&task, "wave", 4, TP2P_UNKNOWN_IGNORE, &id) == TP2P_OK &&
              id == TP2P_EPSILON,
          "ignore: TP2P_EPSILON");
    id = 7;
    CHECK(tp2p_task_resolve(&task, "wave", 4, TP2P_UNKNOWN_ERROR, &id) == TP2P_ERR_UNKNOWN_NAME &&
              id == 7,
          "error: refused, *event unchanged");
    CHECK(tp2p_task_resolve(&task, "wave", 4, (tp2p_unknown_event)9, &id) == TP2P_ERR_UNKNOWN_NAME,
          "a rule that is not a tp2p_unknown_event");
    CHECK(tp2p_task_resolve(&task, "wave", 4, TP2P_UNKNOWN_OFF_TASK, NULL) == TP2P_ERR_NULL, "NULL out");
    CHECK(tp2p_task_resolve(NULL, "wave", 4, TP2P_UNKNOWN_OFF_TASK, &id) == TP2P_ERR_NULL, "NULL task");
    CHECK(tp2p_task_resolve(&task, NULL, 4, TP2P_UNKNOWN_OFF_TASK, &id) == TP2P_ERR_NULL, "NULL name");
    return NULL;
}

/* ---- errors, NULL, statuses ---- */

static const char *step_errors(const checks_inputs *in) {
    static const uint16_t unknown[] = {2, 3, 64, 1000, 0xFFFDu};
    tp2p_task task;
    tp2p_monitor m, before;
    tp2p_step s = {TP2P_STEP_EPSILON, 7, 7};
    size_t i;
    const char *err = load(&task, in->golden, in->golden_len);
    if (err) return err;
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "monitor_init");
    CHECK(tp2p_monitor_step(&m, 0, &s) == TP2P_OK, "step");
    memcpy(&before, &m, sizeof m);
    for (i = 0; i < sizeof unknown / sizeof unknown[0]; i++) {
        tp2p_step untouched = {TP2P_STEP_EPSILON, 7, 7};
        CHECK(tp2p_monitor_step(&m, unknown[i], &untouched) == TP2P_ERR_UNKNOWN_EVENT, "unknown");
        CHECK(untouched.from == 7 && untouched.to == 7, "a refused step leaves *step");
    }
    CHECK(memcmp(&before, &m, sizeof m) == 0, "a refused step changes nothing");
    /* A long off-task run: the linear score underflows, the log score keeps the sign. */
    for (i = 0; i < 10000; i++) {
        CHECK(tp2p_monitor_step(&m, 0, &s) == TP2P_OK && s.kind == TP2P_STEP_DEVIATED, "off-task");
    }
    CHECK(tp2p_monitor_score(&m) == 0.0, "the linear score underflows, as documented");
    {
        double before_log = tp2p_monitor_log_score(&m);
        CHECK(tp2p_monitor_step(&m, 1, &s) == TP2P_OK && s.kind == TP2P_STEP_ADVANCED, "advance");
        CHECK(tp2p_monitor_log_score(&m) > before_log, "log score rose");
    }
    return NULL;
}

static const char *null_arguments(const checks_inputs *in) {
    tp2p_task task;
    tp2p_monitor m;
    tp2p_shaper sh;
    tp2p_step s = {TP2P_STEP_ADVANCED, 0, 1};
    uint16_t id = 9;
    const char *name = NULL;
    size_t len = 0;
    const char *err = load(&task, in->golden, in->golden_len);
    if (err) return err;
    CHECK(tp2p_task_load(NULL, in->golden, in->golden_len) == TP2P_ERR_NULL, "load: task");
    CHECK(tp2p_task_event(NULL, "open_door", 9, &id) == TP2P_ERR_NULL, "event: task");
    CHECK(tp2p_task_event(&task, NULL, 9, &id) == TP2P_ERR_NULL, "event: name");
    CHECK(tp2p_task_event(&task, "open_door", 9, NULL) == TP2P_ERR_NULL, "event: out");
    CHECK(tp2p_task_event(&task, "open_doorX", 10, &id) == TP2P_ERR_UNKNOWN_NAME, "unknown name");
    CHECK(tp2p_task_event(&task, "open_door", 4, &id) == TP2P_ERR_UNKNOWN_NAME, "a prefix");
    CHECK(tp2p_task_event(&task, "\xFF", 1, &id) == TP2P_ERR_UNKNOWN_NAME && id == 9, "not UTF-8");
    CHECK(tp2p_task_name(NULL, 0, &name, &len) == TP2P_ERR_NULL, "name: task");
    CHECK(tp2p_task_name(&task, 0, NULL, &len) == TP2P_ERR_NULL, "name: name");
    CHECK(tp2p_task_name(&task, 0, &name, NULL) == TP2P_ERR_NULL, "name: len");
    CHECK(tp2p_task_name(&task, EPS, &name, &len) == TP2P_ERR_UNKNOWN_EVENT, "name of eps");
    CHECK(tp2p_task_name(&task, 2, &name, &len) == TP2P_ERR_UNKNOWN_EVENT, "name of id 2");
    CHECK(tp2p_task_len(NULL) == 0 && tp2p_task_n_events(NULL) == 0, "len, n_events: NULL");
    CHECK(tp2p_monitor_init(NULL, &task) == TP2P_ERR_NULL, "init: monitor");
    CHECK(tp2p_monitor_init(&m, NULL) == TP2P_ERR_NULL, "init: task");
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "init");
    CHECK(tp2p_monitor_step(NULL, 0, &s) == TP2P_ERR_NULL, "step: monitor");
    CHECK(tp2p_monitor_step(&m, 0, NULL) == TP2P_ERR_NULL, "step: step");
    CHECK(tp2p_monitor_progress(&m) == 0, "a refused step changes nothing");
    tp2p_monitor_reset(NULL);
    CHECK(tp2p_monitor_progress(NULL) == 0 && !tp2p_monitor_done(NULL), "progress, done: NULL");
    CHECK(tp2p_monitor_len(NULL) == 0 && tp2p_monitor_deviations(NULL) == 0, "len, deviations");
    CHECK(tp2p_monitor_expected(NULL) == EPS, "expected: NULL");
    CHECK(isnan(tp2p_monitor_score(NULL)) && isnan(tp2p_monitor_log_score(NULL)), "scores: NaN");
    CHECK(tp2p_shaper_paper(NULL, 1.0, 0.1) == TP2P_ERR_NULL, "paper: NULL");
    CHECK(tp2p_shaper_potential(NULL, 0.9, 1.0) == TP2P_ERR_NULL, "potential: NULL");
    CHECK(tp2p_shaper_paper(&sh, 1.0, 0.1) == TP2P_OK, "paper");
    CHECK(isnan(tp2p_shaper_reward(NULL, 0.5, &s, 2, TP2P_EPISODE_RUNNING).shaping), "reward: shaper");
    CHECK(isnan(tp2p_shaper_reward(&sh, 0.5, NULL, 2, TP2P_EPISODE_RUNNING).shaping), "reward: step");
    CHECK(tp2p_shaper_reward(&sh, 0.5, NULL, 2, TP2P_EPISODE_RUNNING).env == 0.5, "reward: env as given");
    return NULL;
}

static const char *not_loaded(const checks_inputs *in) {
    static tp2p_task zeroed_task; /* .bss: never loaded */
    static tp2p_shaper zeroed_shaper;
    tp2p_monitor m;
    tp2p_step s = {TP2P_STEP_ADVANCED, 0, 1};
    uint16_t id;
    tp2p_task task;
    const char *err = load(&task, in->golden, in->golden_len);
    if (err) return err;
    CHECK(tp2p_task_len(&zeroed_task) == 0, "zeroed task: len 0");
    CHECK(tp2p_task_event(&zeroed_task, "open_door", 9, &id) == TP2P_ERR_NOT_LOADED, "event");
    CHECK(tp2p_monitor_init(&m, &zeroed_task) == TP2P_ERR_NOT_LOADED, "init from zeroed task");
    CHECK(isnan(tp2p_shaper_reward(&zeroed_shaper, 0.0, &s, 2, TP2P_EPISODE_RUNNING).shaping), "zeroed shaper");
    CHECK(tp2p_task_load(&task, in->golden, 3) == TP2P_ERR_TRUNCATED, "reload fails");
    CHECK(tp2p_task_event(&task, "open_door", 9, &id) == TP2P_ERR_NOT_LOADED, "after failed load");
    CHECK(tp2p_task_load(&task, NULL, 49) == TP2P_ERR_NULL, "NULL bytes");
    CHECK(tp2p_task_len(&task) == 0, "NULL bytes leave the task unloaded");
    return NULL;
}

static const char *statuses(const checks_inputs *in) {
    int i, j;
    (void)in;
    for (i = TP2P_OK; i <= TP2P_ERR_BAD_SCALE; i++) {
        const char *text = tp2p_status_str((tp2p_status)i);
        CHECK(text != NULL && text[0] != '\0', "every status has a text");
        CHECK(strcmp(text, "unknown status") != 0, "a known status");
        for (j = TP2P_OK; j < i; j++)
            CHECK(strcmp(text, tp2p_status_str((tp2p_status)j)) != 0, "texts are distinct");
    }
    CHECK(strcmp(tp2p_status_str(TP2P_OK), "ok") == 0, "TP2P_OK is ok");
    CHECK(strcmp(tp2p_status_str((tp2p_status)(TP2P_ERR_BAD_SCALE + 1)), "unknown status") == 0,
          "past the last status");
    CHECK(strcmp(tp2p_status_str((tp2p_status)-1), "unknown status") == 0, "negative status");
    CHECK(sizeof(tp2p_task) == TP2P_TASK_SIZE && sizeof(tp2p_monitor) == TP2P_MONITOR_SIZE,
          "sizes");
    return NULL;
}

/* ---- shaping ---- */

static const char *example2_run(const checks_inputs *in, tp2p_step steps[4]) {
    static const uint16_t word[] = {0, 0, 0xFFFFu, 1};
    tp2p_task task;
    tp2p_monitor m;
    int i;
    const char *err = load(&task, in->golden, in->golden_len);
    if (err) return err;
    CHECK(tp2p_monitor_init(&m, &task) == TP2P_OK, "monitor_init");
    for (i = 0; i < 4; i++) CHECK(tp2p_monitor_step(&m, word[i], &steps[i]) == TP2P_OK, "step");
    return NULL;
}

static const char *shaper_paper(const checks_inputs *in) {
    static const double want[] = {1.0, -0.1, 0.0, 1.0};
    tp2p_step steps[4];
    tp2p_shaper sh;
    double total = 0.0;
    int i;
    const char *err = example2_run(in, steps);
    if (err) return err;
    CHECK(tp2p_shaper_paper(&sh, 1.0, 0.1) == TP2P_OK, "paper shaper");
    for (i = 0; i < 4; i++) {
        tp2p_reward r = tp2p_shaper_reward(&sh, 0.5, &steps[i], 2, TP2P_EPISODE_RUNNING);
        CHECK(r.env == 0.5 && r.shaping == want[i], "Def. 4.7: +r_p, -r_c, 0, +r_p");
        total += r.shaping;
    }
    CHECK(close_to(total, 1.9), "sum of shaping terms = 1.9");
    steps[0].kind = 3;
    CHECK(isnan(tp2p_shaper_reward(&sh, 0.5, &steps[0], 2, TP2P_EPISODE_RUNNING).shaping), "kind 3: NaN");
    return NULL;
}

static const char *shaper_potential(const checks_inputs *in) {
    /* Phi(k) = scale k / n = k with scale 2, n 2; F = gamma Phi(k') - Phi(k); Phi = 0 at the end. */
    static const double want[] = {0.9, -0.1, -0.1, -1.0};
    tp2p_step steps[4];
    tp2p_shaper sh;
    double sum = 0.0;
    int i;
    const char *err = example2_run(in, steps);
    if (err) return err;
    CHECK(tp2p_shaper_potential(&sh, 0.9, 2.0) == TP2P_OK, "potential shaper");
    for (i = 0; i < 4; i++) {
        tp2p_episode_end end = i == 3 ? TP2P_EPISODE_TERMINATED : TP2P_EPISODE_RUNNING;
        tp2p_reward r = tp2p_shaper_reward(&sh, 0.25, &steps[i], 2, end);
        CHECK(r.env == 0.25 && close_to(r.shaping, want[i]), "F = gamma Phi(k') - Phi(k)");
    }
    /* Cut off by a time limit at the last step: not terminal, so gamma Phi(2) - Phi(1). */
    CHECK(close_to(tp2p_shaper_reward(&sh, 0.0, &steps[3], 2, TP2P_EPISODE_TRUNCATED).shaping, 0.8),
          "truncated: shaped as running");
    CHECK(isnan(tp2p_shaper_reward(&sh, 0.0, &steps[3], 2, (tp2p_episode_end)7).shaping),
          "an end that is not a tp2p_episode_end: NaN");
    CHECK(tp2p_episode_end_from_flags(true, true) == TP2P_EPISODE_TERMINATED &&
              tp2p_episode_end_from_flags(false, true) == TP2P_EPISODE_TRUNCATED &&
              tp2p_episode_end_from_flags(false, false) == TP2P_EPISODE_RUNNING,
          "from_flags: terminated wins");
    /* gamma = 1: the terms telescope to -Phi(k_0) = 0 over an episode that terminates. */
    CHECK(tp2p_shaper_potential(&sh, 1.0, 2.0) == TP2P_OK, "potential shaper");
    for (i = 0; i < 4; i++) {
        tp2p_episode_end end = tp2p_episode_end_from_flags(i == 3, false);
        sum += tp2p_shaper_reward(&sh, 0.0, &steps[i], 2, end).shaping;
    }
    CHECK(sum == 0.0, "undiscounted potential shaping telescopes to 0");
    return NULL;
}

static const char *shaper_rejections(const checks_inputs *in) {
    tp2p_shaper sh;
    tp2p_step s = {TP2P_STEP_ADVANCED, 0, 1};
    (void)in;
    CHECK(tp2p_shaper_paper(&sh, -1.0, 0.0) == TP2P_ERR_BAD_BONUS, "r_p < 0");
    CHECK(isnan(tp2p_shaper_reward(&sh, 0.0, &s, 2, TP2P_EPISODE_RUNNING).shaping), "a refused shaper is unset");
    CHECK(tp2p_shaper_paper(&sh, 1.0, nan("")) == TP2P_ERR_BAD_BONUS, "r_c NaN");
    CHECK(tp2p_shaper_potential(&sh, 0.0, 1.0) == TP2P_ERR_BAD_GAMMA, "gamma 0");
    CHECK(tp2p_shaper_potential(&sh, 1.1, 1.0) == TP2P_ERR_BAD_GAMMA, "gamma > 1");
    CHECK(tp2p_shaper_potential(&sh, nan(""), 1.0) == TP2P_ERR_BAD_GAMMA, "gamma NaN");
    CHECK(tp2p_shaper_potential(&sh, 0.9, HUGE_VAL) == TP2P_ERR_BAD_SCALE, "scale inf");
    return NULL;
}

/* ---- the list ---- */

static const struct {
    const char *name;
    check_fn fn;
} CHECKS[] = {
    {"example2_scores", example2_scores},
    {"example2_steps", example2_steps},
    {"example2_compiled_equals_dense_all_words_len_le_8", example2_all_words},
    {"host_file_loads", host_file_loads},
    {"host_file_compiled_equals_dense_all_words_len_le_5", host_all_words},
    {"truncated_files_each_truncated", truncations},
    {"corrupted_bytes_each_status", corrupted_each_error},
    {"corrupted_bytes_never_crash", corrupted_never_crash},
    {"step_errors_change_nothing", step_errors},
    {"other_event_is_off_task", other_is_off_task},
    {"unknown_names_follow_the_rule", resolve_names},
    {"null_arguments_are_errors", null_arguments},
    {"not_loaded_storage_is_refused", not_loaded},
    {"status_strings", statuses},
    {"reward_shaper_paper_def_4_7", shaper_paper},
    {"reward_shaper_potential", shaper_potential},
    {"reward_shaper_rejections", shaper_rejections},
};

int checks_count(void) { return (int)(sizeof CHECKS / sizeof CHECKS[0]); }

int checks_run(const checks_inputs *in, checks_report report) {
    int i, failed = 0;
    for (i = 0; i < checks_count(); i++) {
        const char *failure = CHECKS[i].fn(in);
        failed += failure != NULL;
        report(CHECKS[i].name, failure);
    }
    return failed;
}
