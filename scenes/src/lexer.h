/* The scene-language lexer: turns one source buffer into tokens on demand.
 *
 * Tokens point into the buffer (no allocation per token) and carry their line and
 * column (1-based, columns count bytes). Numbers are scanned by hand and converted
 * exactly: the common short decimals through Clinger's fast path, the rest through
 * strtod, so every value is the correctly rounded double (POV-Ray's own conversion).
 * Private to the scenes module. */
#ifndef SCENES_LEXER_H
#define SCENES_LEXER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/status.h"
#include "keywords.h"

typedef enum tok_kind {
    TOK_EOF,
    TOK_NUMBER,
    TOK_STRING,    /* text/len: the characters between the quotes, escapes untouched */
    TOK_IDENT,     /* a name that is not a keyword */
    TOK_KEYWORD,   /* id: kw_id */
    TOK_DIRECTIVE, /* id: dir_id; text/len: the word after '#' */
    TOK_LBRACE,
    TOK_RBRACE,
    TOK_LT,
    TOK_GT,
    TOK_LPAREN,
    TOK_RPAREN,
    TOK_LBRACKET,
    TOK_RBRACKET,
    TOK_COMMA,
    TOK_SEMI,
    TOK_PLUS,
    TOK_MINUS,
    TOK_STAR,
    TOK_SLASH,
    TOK_EQUALS,
    TOK_DOT,
    TOK_QUESTION,
    TOK_COLON,
    TOK_BANG,
    TOK_AMP,
    TOK_BAR
} tok_kind;

typedef enum kw_category {
    KWC_SUPPORTED,    /* the parser handles it */
    KWC_UNSUP_OBJECT, /* a POV-Ray object (or atmosphere) we do not read */
    KWC_UNSUPPORTED   /* another POV-Ray keyword we do not read */
} kw_category;

typedef enum kw_id {
    KW_NONE = 0,
#define KW_ENUM(e, s, c) KW_##e,
    SCENE_KEYWORDS(KW_ENUM)
#undef KW_ENUM
        KW_COUNT
} kw_id;

typedef enum dir_id {
    DIR_VERSION,
    DIR_INCLUDE,
    DIR_DECLARE,
    DIR_LOCAL,
    DIR_UNSUPPORTED /* a POV-Ray directive we do not read (#macro, #while, ...) */
} dir_id;

typedef struct token {
    tok_kind kind;
    int id;           /* kw_id for TOK_KEYWORD, dir_id for TOK_DIRECTIVE */
    const char *text; /* into the source buffer */
    uint32_t len;
    uint32_t line, col;
    uint32_t file; /* the parser's index of the source file */
    double num;    /* TOK_NUMBER */
} token;

typedef struct lexer {
    const char *begin; /* the buffer, for the position of its end */
    const char *p, *end;
    const char *line_start;
    uint32_t line;
    uint32_t file;
    const char *file_name; /* for error messages; borrowed */
} lexer;

/* `src` (not NUL-terminated, may hold NUL bytes) must outlive the lexer and its tokens. */
void scene__lexer_init(lexer *lx, const char *src, size_t len, uint32_t file,
                       const char *file_name);

/* The next token. At the end of the buffer, TOK_EOF (again on every later call), placed
 * just past the last character of the last line: a final newline ends that line, it
 * does not open an empty one (so "a {\n" ends at 1:4, not 2:1).
 * Fails with BO_ERR_PARSE, err holding file:line:col, for an unterminated comment or
 * string, a character that starts no token, a malformed or out-of-range number
 * (1e400), an unknown directive. */
bo_status scene__lexer_next(lexer *lx, token *tok /* out */, bo_error *err);

/* The fast path for the vector literals of mesh data, called with lx just past a '<'
 * token: when the text up to the closing '>' is nothing but 2 to 5 numbers, each after
 * optional '+'/'-' signs, separated by ',' with blanks and newlines between tokens,
 * stores the values (a '-' negating as the expression parser does, the number converted
 * exactly as scene__lexer_next converts it), leaves lx just past the '>' and returns
 * true. Otherwise (a comment, an identifier, an operator, a malformed or out-of-range
 * number, a directive, the end of the buffer, 1 or 6 components, ...) returns false and
 * leaves lx unchanged, for the general parser to read the same text token by token,
 * errors included. Never fails. */
bool scene__lexer_vector(lexer *lx, double out[5] /* out */, uint32_t *n /* out */);

/* The separator between list entries, fast: when the text from lx is blanks and
 * newlines, at most one ',', and then '<', reads up to that '<' (the ',' consumed), sets
 * *tok to the '<' token exactly as scene__lexer_next would and returns true. Otherwise
 * returns false with lx and *tok unchanged. Never fails. */
bool scene__lexer_next_lt(lexer *lx, token *tok /* out */);

/* KW_NONE when `s` is no keyword. */
kw_id scene__keyword_lookup(const char *s, size_t len);
const char *scene__keyword_name(kw_id kw);
kw_category scene__keyword_category(kw_id kw);
/* For tests: true when the keyword table is strictly sorted. */
int scene__keywords_sorted(void);

#endif
