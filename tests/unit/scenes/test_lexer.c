/* The scene lexer (white-box, through scenes/src/lexer.h): token kinds and positions,
 * exact number conversion, nested comments, and its errors with their positions. */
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

int main(int argc, char **argv) {
    static const bo_test_case cases[] = {
        BO_TEST(test_keyword_table_sorted), BO_TEST(test_tokens_and_positions),
        BO_TEST(test_nested_comments),      BO_TEST(test_numbers_exact),
        BO_TEST(test_errors),               BO_TEST(test_directives),
        BO_TEST(test_tiny_and_dot),         BO_TEST(test_bom_skipped),
    };
    return bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
}
