/* Expressions through the public parser: a light's position shows the value. */
#include <math.h>
#include <stdlib.h>

#include "parse_util.h"

/* The value of a 3-vector expression, via light_source { EXPR }. */
static int eval3(const char *expr, const char *decls, double out[3]) {
    char src[4096];
    snprintf(src, sizeof src, "#version 3.7;\n%s\nlight_source { %s }\n", decls, expr);
    scene *s = parse_ok(src, NULL, NULL);
    if (!s) {
        return 0;
    }
    memcpy(out, s->lights[0].position, sizeof(double) * 3);
    scene_destroy(s);
    return 1;
}

static void check3(const char *expr, const char *decls, double x, double y, double z) {
    double v[3] = {-1e300, -1e300, -1e300}; /* never a valid answer */
    if (!eval3(expr, decls, v)) {
        fprintf(stderr, "  for %s\n", expr);
        return;
    }
    if (!(fabs(v[0] - x) <= 1e-12 && fabs(v[1] - y) <= 1e-12 && fabs(v[2] - z) <= 1e-12)) {
        fprintf(stderr, "%s = <%.17g, %.17g, %.17g>, want <%g, %g, %g>\n", expr, v[0], v[1],
                v[2], x, y, z);
        ++bo_test_failures;
    }
}

static void test_precedence_and_signs(void) {
    check3("1 + 2 * 3", "", 7, 7, 7);
    check3("(1 + 2) * 3", "", 9, 9, 9);
    check3("-2 * -3 - - 1", "", 7, 7, 7);
    check3("8 / 2 / 2", "", 2, 2, 2);
    check3("1 - 2 - 3", "", -4, -4, -4);
    check3("<1, 2, 3> * <2, 0.5, -1>", "", 2, 1, -3); /* component-wise */
    check3("2 * x + y / 2 - z", "", 2, 0.5, -1);
    check3("-<1, 2, 3>", "", -1, -2, -3);
}

static void test_functions_and_constants(void) {
    check3("<sqrt(16), abs(-3), pow(2, 10)>", "", 4, 3, 1024);
    check3("<min(3, 1, 2), max(-1, -5), mod(-7, 3)>", "", 1, -1, -1);
    check3("<int(-2.7), floor(-2.5), ceil(2.1)>", "", -2, -3, 3);
    check3("<degrees(pi), radians(90), log(1000)>", "", 180, 3.1415926535897932 / 2, 3);
    check3("<ln(exp(2)), atan2(0, -1), cos(0)>", "", 2, 3.1415926535897932, 1);
    check3("vnormalize(<3, 0, 4>)", "", 0.6, 0, 0.8);
    check3("vcross(y, z) * vlength(<0, 3, 4>) + vdot(x, <2, 2, 2>)", "", 7, 2, 2);
    check3("<true, off, yes>", "", 1, 0, 1);
}

static void test_identifiers(void) {
    check3("A * V", "#declare A = 2;\n#declare V = <1, 2, 3>;", 2, 4, 6);
    check3("<V.z, V.y, V.x>", "#declare V = <1, 2, 3>;", 3, 2, 1);
    check3("A", "#declare A = 1;\n#declare A = A + 1;", 2, 2, 2); /* redefinition */
    check3("C", "#declare C = rgb <0.1, 0.2, 0.3>;", 0.1, 0.2, 0.3);
}

static void test_errors_with_positions(void) {
    CHECK_PARSE_ERROR("light_source { 1 / 0 }", BO_ERR_PARSE, 1, 18, "division by zero");
    CHECK_PARSE_ERROR("light_source { sqrt(-1) }", BO_ERR_PARSE, 1, 16, "not a finite");
    CHECK_PARSE_ERROR("light_source { <1, 2, 3> + <1, 2> }", BO_ERR_PARSE, 1, 26,
                      "3 and 2 components");
    CHECK_PARSE_ERROR("light_source { <1, <2, 3>, 4> }", BO_ERR_PARSE, 1, 20,
                      "expected a float as vector component");
    CHECK_PARSE_ERROR("light_source { max(1) }", BO_ERR_PARSE, 1, 16, "at least 2");
    CHECK_PARSE_ERROR("light_source { Q }", BO_ERR_PARSE, 1, 16, "undeclared identifier 'Q'");
    CHECK_PARSE_ERROR("light_source { x.q }", BO_ERR_PARSE, 1, 18, "after '.'");
    CHECK_PARSE_ERROR("light_source { (1 + 2 }", BO_ERR_PARSE, 1, 23, "')' to close the '('");
    CHECK_PARSE_ERROR("light_source { 1e308 * 10 }", BO_ERR_PARSE, 1, 22, "operator '*'");
}

/* The nesting cap holds at exactly max_nesting levels: the light_source block is one, so
 * 63 parentheses fit in 64 and 64 do not. */
static void test_nesting_cap(void) {
    char src[512];
    for (int depth = 63; depth <= 64; ++depth) {
        int k = snprintf(src, sizeof src, "light_source { ");
        for (int i = 0; i < depth; ++i) {
            src[k++] = '(';
        }
        src[k++] = '1';
        for (int i = 0; i < depth; ++i) {
            src[k++] = ')';
        }
        snprintf(src + k, sizeof src - (size_t)k, " }");
        scene *s = NULL;
        bo_error err;
        bo_error_clear(&err);
        bo_status st = scene_parse_string(src, strlen(src), "t.pov", NULL, &s, NULL, &err);
        CHECK_EQ(st, depth == 63 ? BO_OK : BO_ERR_LIMIT);
        if (depth == 64) {
            CHECK_EQ(err.column, 16 + 63);
            CHECK_CONTAINS(err.message, "nesting deeper than 64");
        }
        scene_destroy(s);
    }
    /* A run of signs is a loop, not recursion: a million of them parse. */
    size_t n = 1000000;
    char *big = malloc(n + 64);
    memcpy(big, "light_source { ", 15);
    memset(big + 15, '-', n);
    memcpy(big + 15 + n, "1 }", 4);
    scene *s = NULL;
    CHECK_OK(scene_parse_string(big, strlen(big), "t.pov", NULL, &s, NULL, NULL), NULL);
    if (s) {
        CHECK_DBL_EQ(s->lights[0].position[0], 1.0); /* an even number of minus signs */
    }
    scene_destroy(s);
    free(big);
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_precedence_and_signs), BO_TEST(test_functions_and_constants),
        BO_TEST(test_identifiers),          BO_TEST(test_errors_with_positions),
        BO_TEST(test_nesting_cap),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
