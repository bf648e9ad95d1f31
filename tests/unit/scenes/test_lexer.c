/* The scene lexer (white-box, through scenes/src/lexer.h): token kinds and positions,
 * exact number conversion, nested comments, and its errors with their positions. */
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "lexer.h"

static void lex_all(const char *src, token *toks, int max, int *n, bo_error *err) {
    lexer lx;
    scene__lexer_init(&lx, src, strlen(src), 0, "t.pov");
    *n = 0;
    bo_error_clear(err);
    while (*n < max) {
        if (scene__lexer_next(&lx, &toks[*n], err) != BO_OK) {
            return;
        }
        if (toks[(*n)++].kind == TOK_EOF) {
            return;
        }
    }
}

static void test_keyword_table_sorted(void) {
    CHECK(scene__keywords_sorted());
    CHECK_EQ(scene__keyword_lookup("mesh2", 5), KW_MESH2);
    CHECK_EQ(scene__keyword_lookup("mesh", 4), KW_MESH);
    CHECK_EQ(scene__keyword_lookup("x", 1), KW_X);
    CHECK_EQ(scene__keyword_lookup("Mesh2", 5), KW_NONE); /* case-sensitive, as POV-Ray */
    CHECK_EQ(scene__keyword_category(KW_SPHERE), KWC_UNSUP_OBJECT);
    CHECK_STR_EQ(scene__keyword_name(KW_VERTEX_VECTORS), "vertex_vectors");
}

static void test_tokens_and_positions(void) {
    token t[32];
    int n;
    bo_error err;
    lex_all("mesh2 {\n  <1, -2.5>\t// c\n #declare Foo=\"s\\\"x\" }", t, 32, &n, &err);
    CHECK_EQ(err.status, BO_OK);
    CHECK_EQ(n, 14);
    CHECK_EQ(t[0].kind, TOK_KEYWORD);
    CHECK_EQ(t[0].id, KW_MESH2);
    CHECK_EQ(t[0].line, 1);
    CHECK_EQ(t[0].col, 1);
    CHECK_EQ(t[1].kind, TOK_LBRACE);
    CHECK_EQ(t[1].col, 7);
    CHECK_EQ(t[2].kind, TOK_LT);
    CHECK_EQ(t[2].line, 2);
    CHECK_EQ(t[2].col, 3);
    CHECK_EQ(t[3].kind, TOK_NUMBER);
    CHECK_DBL_EQ(t[3].num, 1.0);
    CHECK_EQ(t[5].kind, TOK_MINUS);
    CHECK_DBL_EQ(t[6].num, 2.5);
    CHECK_EQ(t[6].col, 8);
    CHECK_EQ(t[8].kind, TOK_DIRECTIVE);
    CHECK_EQ(t[8].id, DIR_DECLARE);
    CHECK_EQ(t[8].line, 3);
    CHECK_EQ(t[8].col, 2);
    CHECK_EQ(t[9].kind, TOK_IDENT);
    CHECK_EQ(t[9].len, 3);
    CHECK_EQ(t[11].kind, TOK_STRING);
    CHECK_EQ(t[11].len, 4); /* s\"x: escapes are kept, the quote does not end it */
    CHECK_EQ(t[13].kind, TOK_EOF);
}

static void test_nested_comments(void) {
    token t[8];
    int n;
    bo_error err;
    lex_all("/* a /* b */ c */ 7 /* x\n */ 8", t, 8, &n, &err);
    CHECK_EQ(err.status, BO_OK);
    CHECK_EQ(n, 3);
    CHECK_DBL_EQ(t[0].num, 7.0);
    CHECK_EQ(t[1].line, 2);
    CHECK_EQ(t[1].col, 5);
}

/* Every number must be the correctly rounded double: compare with strtod on many
 * decimal spellings, short (fast path) and long (slow path). */
static void test_numbers_exact(void) {
    uint64_t rng = 42;
    char buf[64];
    int mismatches = 0;
    for (int i = 0; i < 200000; ++i) {
        uint64_t r = bo_test_rand_u64(&rng);
        int digits = 1 + (int)(r % 20), point = (int)((r >> 8) % (uint64_t)(digits + 1));
        int exp = (int)((r >> 16) % 80) - 40;
        int k = 0;
        for (int d = 0; d < digits; ++d) {
            if (d == point && d > 0) {
                buf[k++] = '.';
            }
            buf[k++] = (char)('0' + bo_test_rand_u64(&rng) % 10);
        }
        if (r & (1u << 30)) {
            k += snprintf(buf + k, sizeof buf - (size_t)k, "e%d", exp);
        } else {
            buf[k] = '\0';
        }
        token t;
        lexer lx;
        bo_error err;
        bo_error_clear(&err);
        scene__lexer_init(&lx, buf, strlen(buf), 0, "n");
        if (scene__lexer_next(&lx, &t, &err) != BO_OK || t.kind != TOK_NUMBER ||
            t.num != strtod(buf, NULL) || t.len != strlen(buf)) {
            if (mismatches++ < 5) {
                fprintf(stderr, "number '%s': got %.17g want %.17g\n", buf, t.num,
                        strtod(buf, NULL));
            }
        }
    }
    CHECK_EQ(mismatches, 0);
}

static void check_error(const char *src, uint32_t line, uint32_t col, const char *msg) {
    token t[16];
    int n;
    bo_error err;
    lex_all(src, t, 16, &n, &err);
    CHECK_EQ(err.status, BO_ERR_PARSE);
    CHECK_EQ(err.line, line);
    CHECK_EQ(err.column, col);
    CHECK_CONTAINS(err.message, msg);
    CHECK_STR_EQ(err.file, "t.pov");
}

static void test_errors(void) {
    check_error("1 2\n  /* open /* nested */", 2, 3, "unterminated comment");
    check_error("x \"abc", 1, 3, "unterminated string");
    check_error("<1, 1e400>", 1, 5, "number out of range");
    check_error("1e-", 1, 1, "exponent has no digits");
    check_error("\n #ifx", 2, 2, "unknown directive '#ifx'");
    check_error("a $", 1, 3, "unexpected character '$'");
    check_error("a \x01", 1, 3, "byte 0x01");
}

static void test_directives(void) {
    token t[8];
    int n;
    bo_error err;
    lex_all("#version #include # local #macro", t, 8, &n, &err);
    CHECK_EQ(err.status, BO_OK);
    CHECK_EQ(t[0].id, DIR_VERSION);
    CHECK_EQ(t[1].id, DIR_INCLUDE);
    CHECK_EQ(t[2].id, DIR_LOCAL);
    CHECK_EQ(t[3].id, DIR_UNSUPPORTED);
}

static void test_tiny_and_dot(void) {
    token t[8];
    int n;
    bo_error err;
    lex_all("1e-400 .5 V.x 3.", t, 8, &n, &err);
    CHECK_EQ(err.status, BO_OK);
    CHECK_DBL_EQ(t[0].num, 0.0); /* underflow is zero, as strtod */
    CHECK_DBL_EQ(t[1].num, 0.5);
    CHECK_EQ(t[3].kind, TOK_DOT);
    CHECK_DBL_EQ(t[5].num, 3.0);
}

static void test_bom_skipped(void) {
    token t[4];
    int n;
    bo_error err;
    lex_all("\xef\xbb\xbfmesh", t, 4, &n, &err);
    CHECK_EQ(err.status, BO_OK);
    CHECK_EQ(t[0].id, KW_MESH);
    CHECK_EQ(t[0].col, 1);
}

/* The end of the buffer sits on the last line: a final newline (LF or CRLF) ends that
 * line rather than opening a new one; blank lines after it are lines of their own. The
 * same position comes back on every later call. */
static void test_eof_position(void) {
    static const struct {
        const char *src;
        uint32_t line, col;
    } cases[] = {
        {"", 1, 1},          {"\n", 1, 1},        {"ab", 1, 3},        {"ab\n", 1, 3},
        {"ab\r\n", 1, 3},    {"a\nbcd\n", 2, 4},   {"a\n\n", 2, 1},     {"a\n\r\n", 2, 1},
        {"a // c\n", 1, 7}, {"\xef\xbb\xbf" "ab\n", 1, 3},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
        token t[4];
        int n;
        bo_error err;
        lex_all(cases[i].src, t, 4, &n, &err);
        CHECK_EQ(err.status, BO_OK);
        CHECK_EQ(t[n - 1].kind, TOK_EOF);
        CHECK_EQ(t[n - 1].line, cases[i].line);
        CHECK_EQ(t[n - 1].col, cases[i].col);
    }
    lexer lx;
    token a, b;
    scene__lexer_init(&lx, "x\n", 2, 0, "t.pov");
    CHECK_OK(scene__lexer_next(&lx, &a, NULL), NULL);
    CHECK_OK(scene__lexer_next(&lx, &a, NULL), NULL);
    CHECK_OK(scene__lexer_next(&lx, &b, NULL), NULL);
    CHECK_EQ(b.kind, TOK_EOF);
    CHECK_EQ(a.line, b.line);
    CHECK_EQ(a.col, b.col);
    CHECK_EQ(b.col, 2);
}

/* scene__lexer_vector on text after a '<': the values, and the lexer left past '>' */
static bool fast_vec(const char *after_lt, double v[5], uint32_t *n, lexer *lx) {
    scene__lexer_init(lx, after_lt, strlen(after_lt), 0, "t.pov");
    *n = 0;
    return scene__lexer_vector(lx, v, n);
}

static void test_vector_fast_path(void) {
    double v[5];
    uint32_t n;
    lexer lx;
    CHECK(fast_vec("1, -2.5, 3e2> x", v, &n, &lx));
    CHECK_EQ(n, 3);
    CHECK_DBL_EQ(v[0], 1.0);
    CHECK_DBL_EQ(v[1], -2.5);
    CHECK_DBL_EQ(v[2], 300.0);
    CHECK_EQ(*lx.p, ' '); /* just past the '>' */
    /* blanks and newlines between tokens, sign runs as the expression parser reads them */
    CHECK(fast_vec(" \n -.5 ,\r\n\t- -1, + - 7E-1 ,\f4,\v5\n>\n", v, &n, &lx));
    CHECK_EQ(n, 5);
    CHECK_DBL_EQ(v[0], -0.5);
    CHECK_DBL_EQ(v[1], 1.0);
    CHECK_DBL_EQ(v[2], -0.7);
    CHECK_DBL_EQ(v[4], 5.0);
    CHECK_EQ(lx.line, 4);
    token t;
    bo_error err;
    CHECK_OK(scene__lexer_next(&lx, &t, &err), &err);
    CHECK_EQ(t.kind, TOK_EOF);
    CHECK_EQ(lx.line, 5); /* the final newline was counted... */
    CHECK_EQ(t.line, 4);  /* ...but the end is placed on the last line, past its '>' */
    CHECK_EQ(t.col, 2);
    CHECK(fast_vec("-0, 3., .25>", v, &n, &lx));
    CHECK(signbit(v[0]));
    CHECK_DBL_EQ(v[1], 3.0);
    CHECK_DBL_EQ(v[2], 0.25);
    CHECK(fast_vec("1,2>", v, &n, &lx));
    CHECK_EQ(n, 2);
    /* everything else is left to the token-by-token parser, the lexer untouched */
    static const char *const general[] = {
        "A, 1, 2>",   "1+2, 3, 4>", "1, 2 /* c */, 3>", "(1), 2, 3>", "1e, 2, 3>",
        "1e400, 2, 3>", "1, 2, 3, 4, 5, 6>", "5>",  "1, 2, 3",   "1.2.3, 4, 5>",
        "1 2 3>",     "0x1, 2, 3>", "1, 2, 3 // c\n>", "1, #declare, 3>", "1, 2, 3\0>",
        "1, 2, -x>",  "1, 2, 3*2>", ", 1, 2>",   "1,, 2>",    "1, 2, 3,>",
        "1, 2, <3>>", "1, .x, 2>",  "",          "-",         "1e+>",
    };
    for (size_t i = 0; i < sizeof general / sizeof general[0]; ++i) {
        CHECK(!fast_vec(general[i], v, &n, &lx));
        CHECK(lx.p == general[i]);
        CHECK_EQ(lx.line, 1);
        CHECK(lx.line_start == general[i]);
    }
    /* a literal that needs strtod still takes the fast path: more than 19 digits */
    CHECK(fast_vec("123456789012345678901234, 0.1000000000000000055511151231257827, 1>", v,
                   &n, &lx));
    CHECK_DBL_EQ(v[0], strtod("123456789012345678901234", NULL));
    CHECK_DBL_EQ(v[1], 0.1);
}

/* Both readers of a number give strtod's value: digit counts across the 8-byte chunks of
 * the fast scan and past the 19 digits of the exact path, with and without exponents,
 * at the end of the buffer and before it. */
static void test_vector_numbers_exact(void) {
    uint64_t rng = 7;
    char num[64], text[3 * 64 + 8];
    int mismatches = 0;
    for (int i = 0; i < 100000; ++i) {
        uint64_t r = bo_test_rand_u64(&rng);
        int int_digits = (int)(r % 24), frac_digits = (int)((r >> 8) % 24);
        if (int_digits + frac_digits == 0) {
            int_digits = 1;
        }
        int k = 0;
        for (int d = 0; d < int_digits; ++d) {
            num[k++] = (char)('0' + bo_test_rand_u64(&rng) % 10);
        }
        if (frac_digits > 0 || (r & (1u << 20))) {
            num[k++] = '.';
        }
        for (int d = 0; d < frac_digits; ++d) {
            num[k++] = (char)('0' + bo_test_rand_u64(&rng) % 10);
        }
        if (int_digits == 0 && frac_digits == 0) {
            num[k++] = '0';
        }
        if (r & (1u << 21)) {
            k += snprintf(num + k, sizeof num - (size_t)k, "%s%d", (r & (1u << 22)) ? "e" : "E",
                          (int)((r >> 24) % 80) - 40);
        } else {
            num[k] = '\0';
        }
        double want = strtod(num, NULL);
        snprintf(text, sizeof text, "%s,-%s,%s>", num, num, num);
        double v[5];
        uint32_t n = 0;
        lexer lx;
        bool ok = fast_vec(text, v, &n, &lx);
        if (!ok || n != 3 || v[0] != want || v[1] != -want || v[2] != want ||
            memcmp(&v[0], &want, sizeof want) != 0) {
            if (mismatches++ < 5) {
                fprintf(stderr, "vector '%s': ok %d, got %.17g want %.17g\n", text, ok, v[0],
                        want);
            }
        }
        token t;
        bo_error err;
        bo_error_clear(&err);
        scene__lexer_init(&lx, num, strlen(num), 0, "n");
        if (scene__lexer_next(&lx, &t, &err) != BO_OK || t.kind != TOK_NUMBER ||
            memcmp(&t.num, &want, sizeof want) != 0 || t.len != strlen(num)) {
            if (mismatches++ < 5) {
                fprintf(stderr, "number '%s': got %.17g want %.17g\n", num, t.num, want);
            }
        }
    }
    CHECK_EQ(mismatches, 0);
}

static void test_next_lt(void) {
    static const char *const yes[] = {"<", ",<", ", \n  <", "\n\n ,\n\t<", " <"};
    for (size_t i = 0; i < sizeof yes / sizeof yes[0]; ++i) {
        lexer a, b;
        token ta, tb;
        bo_error err;
        scene__lexer_init(&a, yes[i], strlen(yes[i]), 3, "t.pov");
        b = a;
        CHECK(scene__lexer_next_lt(&a, &ta));
        /* the same token and lexer state as the general scanner after an optional ',' */
        CHECK_OK(scene__lexer_next(&b, &tb, &err), &err);
        if (tb.kind == TOK_COMMA) {
            CHECK_OK(scene__lexer_next(&b, &tb, &err), &err);
        }
        CHECK_EQ(ta.kind, TOK_LT);
        CHECK_EQ(ta.kind, tb.kind);
        CHECK_EQ(ta.id, tb.id);
        CHECK(ta.text == tb.text);
        CHECK_EQ(ta.len, tb.len);
        CHECK_EQ(ta.line, tb.line);
        CHECK_EQ(ta.col, tb.col);
        CHECK_EQ(ta.file, tb.file);
        CHECK_DBL_EQ(ta.num, tb.num);
        CHECK(a.p == b.p);
        CHECK_EQ(a.line, b.line);
        CHECK(a.line_start == b.line_start);
    }
    static const char *const no[] = {"", ",", ",,<", "/* c */<", "// c\n<", "}", "x<",
                                     "#declare A = 1; <", "\0<"};
    for (size_t i = 0; i < sizeof no / sizeof no[0]; ++i) {
        lexer a;
        token t;
        memset(&t, 0, sizeof t);
        size_t len = i == sizeof no / sizeof no[0] - 1 ? 2 : strlen(no[i]);
        scene__lexer_init(&a, no[i], len, 0, "t.pov");
        CHECK(!scene__lexer_next_lt(&a, &t));
        CHECK(a.p == no[i]);
        CHECK_EQ(t.kind, TOK_EOF); /* untouched */
    }
}

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_keyword_table_sorted), BO_TEST(test_tokens_and_positions),
        BO_TEST(test_nested_comments),      BO_TEST(test_numbers_exact),
        BO_TEST(test_errors),               BO_TEST(test_directives),
        BO_TEST(test_tiny_and_dot),         BO_TEST(test_bom_skipped),
        BO_TEST(test_eof_position),         BO_TEST(test_vector_fast_path),
        BO_TEST(test_vector_numbers_exact), BO_TEST(test_next_lt),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
