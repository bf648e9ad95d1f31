/* render__rebase_point (white-box, core's private header): the base point is, on each
 * axis, the median vertex coordinate of a full sort (c[n/2] of the sorted values),
 * rounded to an integer when farther than 1024 from 0, else 0. Checked against qsort on
 * random, clustered, duplicate-heavy, sorted and reversed coordinates and tiny counts. */
#include "check.h"
#include "core/mesh.h"
#include "render_internal.h"

#include <math.h>

static int cmp_float(const void *a, const void *b) {
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* The expected base: sort each axis and take the middle. */
static void reference_base(const float *pos, uint32_t nv, double base[3]) {
    float *c = malloc(sizeof *c * nv);
    for (int k = 0; k < 3; ++k) {
        for (uint32_t i = 0; i < nv; ++i) {
            c[i] = pos[3 * (size_t)i + (size_t)k];
        }
        qsort(c, nv, sizeof *c, cmp_float);
        double m = (double)c[nv / 2];
        base[k] = fabs(m) > 1024.0 ? rint(m) : 0.0;
    }
    free(c);
}

/* kind 0: uniform; 1: few distinct values (ties); 2: sorted; 3: reversed; 4: clusters. */
static float coord(int kind, uint32_t i, uint32_t nv, int axis, uint64_t *s) {
    double off = axis == 0 ? 80000.0 : (axis == 1 ? -5000.5 : 3.0);
    switch (kind) {
        case 0:
            return (float)(off + (bo_test_rand01(s) - 0.5) * 4000.0);
        case 1:
            return (float)(off + (double)(uint32_t)(bo_test_rand01(s) * 4.0) * 1000.0);
        case 2:
            return (float)(off + (double)i);
        case 3:
            return (float)(off + (double)(nv - i));
        default:
            return (float)(off + (bo_test_rand01(s) < 0.5 ? -3000.0 : 3000.0) + bo_test_rand01(s));
    }
}

static void test_median_matches_sort(void) {
    static const uint32_t sizes[] = {1, 2, 3, 4, 5, 7, 64, 1000, 4097};
    uint64_t s = 7;
    int bad = 0;
    for (int kind = 0; kind < 5; ++kind) {
        for (size_t z = 0; z < sizeof sizes / sizeof sizes[0]; ++z) {
            uint32_t nv = sizes[z];
            uint32_t nt = nv / 3 > 0 ? nv / 3 : 1;
            float *pos = malloc(sizeof *pos * 3 * nv);
            uint32_t *idx = malloc(sizeof *idx * 3 * nt);
            for (uint32_t i = 0; i < nv; ++i) {
                for (int k = 0; k < 3; ++k) {
                    pos[3 * (size_t)i + (size_t)k] = coord(kind, i, nv, k, &s);
                }
            }
            for (uint32_t t = 0; t < 3 * nt; ++t) {
                idx[t] = t % nv;
            }
            mesh *m = NULL;
            bo_error err;
            bo_error_clear(&err);
            CHECK_OK(mesh_create(pos, nv, idx, nt, &m, &err), &err);
            double want[3], got[3];
            reference_base(pos, nv, want);
            bool moved = render__rebase_point(m, got);
            for (int k = 0; k < 3; ++k) {
                if (got[k] != want[k]) {
                    fprintf(stderr, "kind %d, %u vertices, axis %d: base %.17g, sort gives %.17g\n",
                            kind, nv, k, got[k], want[k]);
                    ++bad;
                }
            }
            CHECK_EQ(moved, want[0] != 0.0 || want[1] != 0.0 || want[2] != 0.0);
            mesh_destroy(m);
            free(idx);
            free(pos);
        }
    }
    CHECK_EQ(bad, 0);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {BO_TEST(test_median_matches_sort)};
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
