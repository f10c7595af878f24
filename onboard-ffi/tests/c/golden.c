/* The C ABI from C: every golden vector of a GLD1 file (onboard/src/golden/mod.rs documents the
 * format, version 4) decided through mhn_decide and digested through mhn_forward_digest, both
 * bit for bit against what the host recorded, and every error code provoked once.
 *
 * usage: golden MODEL.q8 GOLDEN.gld   (exit 0 when every check passes)
 */
#include "onboard.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond, ...)                   \
    do {                                   \
        if (!(cond)) {                     \
            fprintf(stderr, "FAIL: ");     \
            fprintf(stderr, __VA_ARGS__);  \
            fprintf(stderr, "\n");         \
            failures++;                    \
        }                                  \
    } while (0)

static unsigned char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc(n > 0 ? (size_t)n : 1);
    if (b && fread(b, 1, (size_t)n, f) != (size_t)n) {
        free(b);
        b = NULL;
    }
    fclose(f);
    *len = (size_t)n;
    return b;
}

/* Little-endian readers over the golden file, with a bounds check. */
typedef struct {
    const unsigned char *p;
    size_t len, at;
    int bad;
} Cursor;

static const unsigned char *take(Cursor *c, size_t n) {
    if (c->at + n > c->len) {
        c->bad = 1;
        return NULL;
    }
    const unsigned char *r = c->p + c->at;
    c->at += n;
    return r;
}
static uint8_t u8(Cursor *c) {
    const unsigned char *b = take(c, 1);
    return b ? b[0] : 0;
}
static uint16_t u16(Cursor *c) {
    const unsigned char *b = take(c, 2);
    return b ? (uint16_t)(b[0] | b[1] << 8) : 0;
}
static uint32_t u32(Cursor *c) {
    const unsigned char *b = take(c, 4);
    return b ? (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24 : 0;
}
static float f32(Cursor *c) {
    uint32_t w = u32(c);
    float f;
    memcpy(&f, &w, 4);
    return f;
}

static struct MhnNeighbor neighbors[MHN_MAX_UAV];
static struct MhnGt gts[MHN_MAX_GT + 1];

int main(int argc, char **argv) {
    if (argc < 3 || argc % 2 == 0) {
        fprintf(stderr, "usage: golden MODEL.q8 GOLDEN.gld [BAD_BLOB CODE]...\n");
        return 2;
    }
    size_t blob_len = 0, gold_len = 0;
    unsigned char *blob = read_file(argv[1], &blob_len);
    unsigned char *gold = read_file(argv[2], &gold_len);
    if (!blob || !gold) {
        fprintf(stderr, "cannot read the inputs\n");
        return 2;
    }

    static struct MhnModel model;
    CHECK(mhn_model_init(&model, blob, blob_len) == MHN_OK, "the blob validates");
    struct MhnModelInfo info;
    CHECK(mhn_model_info(&model, &info) == MHN_OK, "model info");

    Cursor c = {gold, gold_len, 0, 0};
    const unsigned char *magic = take(&c, 4);
    CHECK(magic && memcmp(magic, "GLD1", 4) == 0, "golden magic");
    CHECK(u16(&c) == 4, "golden version 4");
    uint16_t count = u16(&c);
    struct MhnParams p;
    CHECK(mhn_params_paper(&p) == MHN_OK, "paper params");
    float *fields[19] = {&p.area_m, &p.v_max_mps, &p.tau_s, &p.d_safe_m, &p.neighbor_radius_m,
                         &p.a_s, &p.b_s, &p.xi_los_db, &p.xi_nlos_db, &p.carrier_hz,
                         &p.height_diff_m, &p.tx_power_w, &p.noise_w, &p.gamma_th,
                         &p.aoi_th_lp_s, &p.aoi_th_sp_s, &p.e_init_j, &p.gnss_sigma_m, &p.gnss_k};
    for (int i = 0; i < 19; i++) *fields[i] = f32(&c);
    p.q_max_lp = u16(&c);
    p.q_max_sp = u16(&c);
    p.minislots = u16(&c);
    p.n_intervals = (uint8_t)u16(&c);
    for (int i = 0; i < 8; i++) p.intervals[i] = u16(&c);
    p.collision = (uint8_t)u16(&c);

    int passed = 0;
    struct MhnView last = {0};
    for (int v = 0; v < count && !c.bad; v++) {
        struct MhnView view;
        memset(&view, 0, sizeof view);
        view.id = u8(&c);
        view.n_neighbors = u8(&c);
        view.n_gts = u16(&c);
        view.x_m = f32(&c);
        view.y_m = f32(&c);
        view.energy_j = f32(&c);
        if (view.n_neighbors > MHN_MAX_UAV - 1 || view.n_gts > MHN_MAX_GT) {
            c.bad = 1;
            break;
        }
        for (int i = 0; i < view.n_neighbors; i++) {
            neighbors[i].id = u8(&c);
            neighbors[i].reserved = u8(&c);
            neighbors[i].age_slots = u16(&c);
            neighbors[i].x_m = f32(&c);
            neighbors[i].y_m = f32(&c);
        }
        for (int i = 0; i < view.n_gts; i++) {
            gts[i].x_m = f32(&c);
            gts[i].y_m = f32(&c);
            gts[i].aoi_lp_s = f32(&c);
            gts[i].aoi_sp_s = f32(&c);
            gts[i].q_lp = u16(&c);
            gts[i].q_sp = u16(&c);
        }
        view.neighbors = neighbors;
        view.gts = gts;
        uint16_t want_gt = u16(&c), want_mv = u16(&c), want_int = u16(&c);
        (void)u16(&c);
        uint32_t want_digest = u32(&c);
        struct MhnDecision d;
        uint32_t digest = 0;
        int rd = mhn_decide(&model, &p, &view, &d);
        int rg = mhn_forward_digest(&model, &p, &view, &digest);
        if (rd == MHN_OK && rg == MHN_OK && d.gt == want_gt && d.mv == want_mv &&
            d.interval == want_int && d.interval_minislots == p.intervals[want_int] &&
            digest == want_digest) {
            passed++;
        } else {
            fprintf(stderr,
                    "vector %d: codes %d %d, decision (%u, %u, %u) want (%u, %u, %u), digest %08x "
                    "want %08x\n",
                    v, rd, rg, d.gt, d.mv, d.interval, want_gt, want_mv, want_int,
                    (unsigned)digest, (unsigned)want_digest);
        }
        last = view;
    }
    CHECK(!c.bad, "the golden file reads whole");
    CHECK(passed == count && count > 0, "golden vectors: %d of %d", passed, count);
    printf("golden vectors: %d/%d bit for bit (decision and digest)\n", passed, count);

    /* Every error code, once each. */
    int codes = 0;
#define CODE(call, want)                                                        \
    do {                                                                        \
        int got = (call);                                                       \
        CHECK(got == (want), "%s returned %d, want %s (%d)", #call, got, #want, \
              (want));                                                          \
        codes++;                                                                \
    } while (0)
    struct MhnDecision d;
    uint32_t digest;
    static struct MhnModel fresh; /* zeroed: never initialized */
    CODE(mhn_params_paper(NULL), MHN_ERR_NULL);
    CODE(mhn_model_init(NULL, blob, blob_len), MHN_ERR_NULL);
    CODE(mhn_model_init(&fresh, NULL, blob_len), MHN_ERR_NULL);
    CODE(mhn_model_info(&fresh, &info), MHN_ERR_UNINITIALIZED);
    CODE(mhn_decide(&fresh, &p, &last, &d), MHN_ERR_UNINITIALIZED);
    CODE(mhn_decide(NULL, &p, &last, &d), MHN_ERR_NULL);
    CODE(mhn_decide(&model, NULL, &last, &d), MHN_ERR_NULL);
    CODE(mhn_decide(&model, &p, NULL, &d), MHN_ERR_NULL);
    CODE(mhn_decide(&model, &p, &last, NULL), MHN_ERR_NULL);
    CODE(mhn_forward_digest(&model, &p, &last, NULL), MHN_ERR_NULL);
    unsigned char *bad = malloc(blob_len);
    memcpy(bad, blob, blob_len);
    bad[blob_len / 2] ^= 0x40;
    CODE(mhn_model_init(&fresh, bad, blob_len), MHN_ERR_BLOB_CRC);
    CODE(mhn_decide(&fresh, &p, &last, &d), MHN_ERR_UNINITIALIZED);
    memcpy(bad, blob, blob_len);
    bad[0] ^= 0xff;
    CODE(mhn_model_init(&fresh, bad, blob_len), MHN_ERR_BLOB_MAGIC);
    memcpy(bad, blob, blob_len);
    bad[4] ^= 0x01; /* the format version, before the CRC is checked */
    CODE(mhn_model_init(&fresh, bad, blob_len), MHN_ERR_BLOB_VERSION);
    CODE(mhn_model_init(&fresh, blob, 10), MHN_ERR_BLOB_TRUNCATED);
    /* One byte short: the CRC (the last word) no longer matches what it covers. */
    CODE(mhn_model_init(&fresh, blob, blob_len - 1), MHN_ERR_BLOB_CRC);
    free(bad);
    struct MhnParams q = p;
    q.area_m = -1.0f;
    CODE(mhn_decide(&model, &q, &last, &d), MHN_ERR_PARAMS);
    q = p;
    q.n_intervals = 9;
    CODE(mhn_decide(&model, &q, &last, &d), MHN_ERR_PARAMS);
    q = p;
    q.collision = 7;
    CODE(mhn_decide(&model, &q, &last, &d), MHN_ERR_PARAMS);
    q = p;
    q.n_intervals = (uint8_t)(p.n_intervals - 1);
    CODE(mhn_decide(&model, &q, &last, &d), MHN_ERR_INTERVALS);
    struct MhnView w = last;
    w.n_gts = MHN_MAX_GT + 1;
    CODE(mhn_decide(&model, &p, &w, &d), MHN_ERR_VIEW_TOO_LARGE);
    w = last;
    w.n_neighbors = MHN_MAX_UAV;
    CODE(mhn_decide(&model, &p, &w, &d), MHN_ERR_VIEW_TOO_LARGE);
    w = last;
    w.n_gts = (uint16_t)(last.n_gts - 1);
    /* An MLP serves exactly its K; a GT-set network (kind 1) any K up to its K_max. */
    int fewer = info.net_kind == 1 ? MHN_OK : MHN_ERR_GT_COUNT;
    CODE(mhn_decide(&model, &p, &w, &d), fewer);
    CODE(mhn_forward_digest(&model, &p, &w, &digest), fewer);
    w = last;
    gts[last.n_gts] = gts[0];
    w.n_gts = (uint16_t)(last.n_gts + 1);
    CODE(mhn_decide(&model, &p, &w, &d), MHN_ERR_TOO_MANY_GTS);
    w = last;
    w.gts = NULL;
    CODE(mhn_decide(&model, &p, &w, &d), MHN_ERR_NULL);
    printf("network kind %u, n_gt %u\n", (unsigned)info.net_kind, (unsigned)info.n_gt);
    printf("error codes: %d checked\n", codes);
    /* Blobs that are wrong behind a valid CRC (a header that does not decode, an unknown
     * observation layout or network kind, dimensions beyond capacity, a quantization
     * parameter out of range): each refused with its own code, the model left
     * uninitialized. */
    int refused = 0;
    for (int i = 3; i + 1 < argc; i += 2) {
        size_t n = 0;
        unsigned char *b = read_file(argv[i], &n);
        CHECK(b != NULL, "cannot read %s", argv[i]);
        if (!b) continue;
        static struct MhnModel m;
        int want = atoi(argv[i + 1]);
        int got = mhn_model_init(&m, b, n);
        CHECK(got == want, "%s: mhn_model_init returned %d, want %d", argv[i], got, want);
        CHECK(mhn_model_info(&m, &info) == MHN_ERR_UNINITIALIZED, "%s: model left uninitialized",
              argv[i]);
        refused++;
        free(b);
    }
    if (refused) printf("bad blobs: %d refused with their codes\n", refused);
    free(blob);
    free(gold);
    if (failures) {
        fprintf(stderr, "%d checks failed\n", failures);
        return 1;
    }
    return 0;
}
