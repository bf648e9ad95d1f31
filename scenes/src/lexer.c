/* Hand-written scanner for the POV-Ray scene language (the subset in lexer.h). Hot path:
 * mesh2 data, i.e. whitespace, '<', numbers, ',' and '>'. */
#include "lexer.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

typedef struct kw_entry {
    const char *name;
    uint8_t len;
    uint8_t category;
} kw_entry;

static const kw_entry keywords[] = {
    {"", 0, KWC_SUPPORTED}, /* KW_NONE */
#define KW_ENTRY(e, s, c) {s, (uint8_t)(sizeof(s) - 1), c},
    SCENE_KEYWORDS(KW_ENTRY)
#undef KW_ENTRY
};

typedef struct dir_entry {
    const char *name;
    dir_id id;
} dir_entry;

/* Directives POV-Ray has; all but four are reported by name as unsupported. */
static const dir_entry directives[] = {
    {"version", DIR_VERSION},      {"include", DIR_INCLUDE},    {"declare", DIR_DECLARE},
    {"local", DIR_LOCAL},          {"macro", DIR_UNSUPPORTED},  {"while", DIR_UNSUPPORTED},
    {"for", DIR_UNSUPPORTED},      {"if", DIR_UNSUPPORTED},     {"ifdef", DIR_UNSUPPORTED},
    {"ifndef", DIR_UNSUPPORTED},   {"else", DIR_UNSUPPORTED},   {"elseif", DIR_UNSUPPORTED},
    {"end", DIR_UNSUPPORTED},      {"switch", DIR_UNSUPPORTED}, {"case", DIR_UNSUPPORTED},
    {"range", DIR_UNSUPPORTED},    {"break", DIR_UNSUPPORTED},  {"debug", DIR_UNSUPPORTED},
    {"warning", DIR_UNSUPPORTED},  {"error", DIR_UNSUPPORTED},  {"undef", DIR_UNSUPPORTED},
    {"default", DIR_UNSUPPORTED},  {"fopen", DIR_UNSUPPORTED},  {"fclose", DIR_UNSUPPORTED},
    {"read", DIR_UNSUPPORTED},     {"write", DIR_UNSUPPORTED},  {"render", DIR_UNSUPPORTED},
    {"statistics", DIR_UNSUPPORTED},
};

/* Exact powers of ten: Clinger's fast path multiplies or divides by one of these. */
static const double pow10_exact[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                       1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                       1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

#define NUMBER_TEXT_MAX 512

void scene__lexer_init(lexer *lx, const char *src, size_t len, uint32_t file,
                       const char *file_name) {
    /* A UTF-8 byte order mark is not text: editors on some systems write one. */
    if (len >= 3 && (unsigned char)src[0] == 0xef && (unsigned char)src[1] == 0xbb &&
        (unsigned char)src[2] == 0xbf) {
        src += 3;
        len -= 3;
    }
    lx->p = src;
    lx->end = src + len;
    lx->line_start = src;
    lx->line = 1;
    lx->file = file;
    lx->file_name = file_name;
}

kw_id scene__keyword_lookup(const char *s, size_t len) {
    size_t lo = 1, hi = KW_COUNT; /* [lo, hi) */
    if (len > 255) {
        return KW_NONE;
    }
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        const kw_entry *e = &keywords[mid];
        size_t n = len < e->len ? len : e->len;
        int c = memcmp(s, e->name, n);
        if (c == 0) {
            c = len < e->len ? -1 : (len > e->len ? 1 : 0);
        }
        if (c == 0) {
            return (kw_id)mid;
        }
        if (c < 0) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    return KW_NONE;
}

const char *scene__keyword_name(kw_id kw) {
    return (unsigned)kw < KW_COUNT ? keywords[kw].name : "?";
}

kw_category scene__keyword_category(kw_id kw) {
    return (unsigned)kw < KW_COUNT ? (kw_category)keywords[kw].category : KWC_UNSUPPORTED;
}

int scene__keywords_sorted(void) {
    for (size_t i = 2; i < KW_COUNT; ++i) {
        const kw_entry *a = &keywords[i - 1], *b = &keywords[i];
        size_t n = a->len < b->len ? a->len : b->len;
        int c = memcmp(a->name, b->name, n);
        if (c > 0 || (c == 0 && a->len >= b->len)) {
            return 0;
        }
    }
    return 1;
}

static uint32_t col_of(const lexer *lx, const char *at) {
    return (uint32_t)(at - lx->line_start) + 1;
}

static bo_status lex_error(lexer *lx, const char *at, bo_error *err, const char *msg,
                           const char *detail) {
    return bo_error_set_at(err, BO_ERR_PARSE, lx->file_name, lx->line, col_of(lx, at), "%s%s",
                           msg, detail);
}

static bool is_digit(char c) {
    return c >= '0' && c <= '9';
}

static bool is_ident_start(char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
}

static bool is_ident_char(char c) {
    return is_ident_start(c) || is_digit(c);
}

/* Skips blanks, newlines and comments. Block comments nest, as in POV-Ray. */
static bo_status skip_space(lexer *lx, bo_error *err) {
    const char *p = lx->p, *end = lx->end;
    for (;;) {
        while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n' || *p == '\f' ||
                           *p == '\v')) {
            if (*p == '\n') {
                ++lx->line;
                lx->line_start = p + 1;
            }
            ++p;
        }
        if (p + 1 < end && p[0] == '/' && p[1] == '/') {
            while (p < end && *p != '\n') {
                ++p;
            }
            continue;
        }
        if (p + 1 < end && p[0] == '/' && p[1] == '*') {
            const char *open = p;
            uint32_t open_line = lx->line;
            const char *open_line_start = lx->line_start;
            uint32_t depth = 1;
            p += 2;
            while (p < end && depth > 0) {
                if (*p == '\n') {
                    ++lx->line;
                    lx->line_start = p + 1;
                    ++p;
                } else if (p + 1 < end && p[0] == '*' && p[1] == '/') {
                    --depth;
                    p += 2;
                } else if (p + 1 < end && p[0] == '/' && p[1] == '*') {
                    ++depth;
                    p += 2;
                } else {
                    ++p;
                }
            }
            if (depth > 0) {
                lx->line = open_line;
                lx->line_start = open_line_start;
                return lex_error(lx, open, err, "unterminated comment", "");
            }
            continue;
        }
        break;
    }
    lx->p = p;
    return BO_OK;
}

/* Digits, optional fraction, optional exponent. Fast exact path when the significand
 * fits in 53 bits and the power of ten is exact; strtod otherwise. */
static bo_status scan_number(lexer *lx, token *tok, bo_error *err) {
    const char *s = lx->p, *p = s, *end = lx->end;
    uint64_t m = 0;
    int ndig = 0, exp10 = 0;
    bool slow = false;
    while (p < end && is_digit(*p)) {
        if (ndig < 19) {
            m = m * 10 + (uint64_t)(*p - '0');
            ndig += m != 0;
        } else {
            slow = true;
        }
        ++p;
    }
    if (p < end && *p == '.') {
        ++p;
        while (p < end && is_digit(*p)) {
            if (ndig < 19) {
                m = m * 10 + (uint64_t)(*p - '0');
                ndig += m != 0;
                --exp10;
            } else {
                slow = true;
            }
            ++p;
        }
    }
    if (p < end && (*p == 'e' || *p == 'E')) {
        const char *e = p + 1;
        bool neg = false;
        if (e < end && (*e == '+' || *e == '-')) {
            neg = *e == '-';
            ++e;
        }
        if (e >= end || !is_digit(*e)) {
            return lex_error(lx, s, err, "malformed number: exponent has no digits", "");
        }
        int ev = 0;
        while (e < end && is_digit(*e)) {
            if (ev < 100000) {
                ev = ev * 10 + (*e - '0');
            }
            ++e;
        }
        exp10 += neg ? -ev : ev;
        p = e;
    }
    double v;
    if (!slow && m <= (UINT64_C(1) << 53) && exp10 >= -22 && exp10 <= 22) {
        v = exp10 < 0 ? (double)m / pow10_exact[-exp10] : (double)m * pow10_exact[exp10];
    } else if (m == 0 && !slow) {
        v = 0.0;
    } else {
        char buf[NUMBER_TEXT_MAX];
        size_t n = (size_t)(p - s);
        if (n >= sizeof buf) {
            return lex_error(lx, s, err, "number literal too long", "");
        }
        memcpy(buf, s, n);
        buf[n] = '\0';
        errno = 0;
        v = strtod(buf, NULL);
        if (!isfinite(v) || (errno == ERANGE && fabs(v) > 1.0)) {
            lx->p = s;
            char what[80];
            size_t k = n < 40 ? n : 40;
            memcpy(what, s, k);
            memcpy(what + k, n > k ? "...'" : "'", n > k ? 5 : 2);
            return lex_error(lx, s, err, "number out of range (beyond double precision): '",
                             what);
        }
    }
    tok->kind = TOK_NUMBER;
    tok->num = v;
    lx->p = p;
    return BO_OK;
}

static bo_status scan_string(lexer *lx, token *tok, bo_error *err) {
    const char *s = lx->p, *p = s + 1, *end = lx->end;
    uint32_t line = lx->line;
    const char *line_start = lx->line_start;
    while (p < end && *p != '"') {
        if (*p == '\\' && p + 1 < end) {
            ++p;
        }
        if (*p == '\n') {
            ++lx->line;
            lx->line_start = p + 1;
        }
        ++p;
    }
    if (p >= end) {
        lx->line = line;
        lx->line_start = line_start;
        return lex_error(lx, s, err, "unterminated string", "");
    }
    tok->kind = TOK_STRING;
    tok->text = s + 1;
    tok->len = (uint32_t)(p - s - 1);
    lx->p = p + 1;
    return BO_OK;
}

static bo_status scan_directive(lexer *lx, token *tok, bo_error *err) {
    const char *s = lx->p, *p = s + 1, *end = lx->end;
    while (p < end && (*p == ' ' || *p == '\t')) {
        ++p;
    }
    const char *w = p;
    while (p < end && is_ident_char(*p)) {
        ++p;
    }
    size_t n = (size_t)(p - w);
    if (n == 0) {
        return lex_error(lx, s, err, "expected a directive name after '#'", "");
    }
    for (size_t i = 0; i < sizeof directives / sizeof directives[0]; ++i) {
        if (strlen(directives[i].name) == n && memcmp(directives[i].name, w, n) == 0) {
            tok->kind = TOK_DIRECTIVE;
            tok->id = (int)directives[i].id;
            tok->text = w;
            tok->len = (uint32_t)n;
            lx->p = p;
            return BO_OK;
        }
    }
    char name[48];
    size_t k = n < 40 ? n : 40;
    memcpy(name, w, k);
    memcpy(name + k, "'", 2);
    return lex_error(lx, s, err, "unknown directive '#", name);
}

static tok_kind punct_kind(char c) {
    switch (c) {
        case '{': return TOK_LBRACE;
        case '}': return TOK_RBRACE;
        case '<': return TOK_LT;
        case '>': return TOK_GT;
        case '(': return TOK_LPAREN;
        case ')': return TOK_RPAREN;
        case '[': return TOK_LBRACKET;
        case ']': return TOK_RBRACKET;
        case ',': return TOK_COMMA;
        case ';': return TOK_SEMI;
        case '+': return TOK_PLUS;
        case '-': return TOK_MINUS;
        case '*': return TOK_STAR;
        case '/': return TOK_SLASH;
        case '=': return TOK_EQUALS;
        case '.': return TOK_DOT;
        case '?': return TOK_QUESTION;
        case ':': return TOK_COLON;
        case '!': return TOK_BANG;
        case '&': return TOK_AMP;
        case '|': return TOK_BAR;
        default: return TOK_EOF; /* not punctuation */
    }
}

bo_status scene__lexer_next(lexer *lx, token *tok, bo_error *err) {
    bo_status st = skip_space(lx, err);
    if (st != BO_OK) {
        return st;
    }
    const char *p = lx->p;
    tok->line = lx->line;
    tok->col = col_of(lx, p);
    tok->file = lx->file;
    tok->text = p;
    tok->id = 0;
    tok->num = 0.0;
    if (p >= lx->end) {
        tok->kind = TOK_EOF;
        tok->len = 0;
        return BO_OK;
    }
    char c = *p;
    if (is_digit(c) || (c == '.' && p + 1 < lx->end && is_digit(p[1]))) {
        st = scan_number(lx, tok, err);
    } else if (is_ident_start(c)) {
        const char *q = p + 1;
        while (q < lx->end && is_ident_char(*q)) {
            ++q;
        }
        kw_id kw = scene__keyword_lookup(p, (size_t)(q - p));
        tok->kind = kw == KW_NONE ? TOK_IDENT : TOK_KEYWORD;
        tok->id = (int)kw;
        lx->p = q;
    } else if (c == '"') {
        st = scan_string(lx, tok, err);
    } else if (c == '#') {
        st = scan_directive(lx, tok, err);
    } else {
        tok_kind k = punct_kind(c);
        if (k == TOK_EOF) {
            char what[24];
            unsigned char uc = (unsigned char)c;
            if (uc >= 0x20 && uc < 0x7f) {
                what[0] = '\'';
                what[1] = c;
                what[2] = '\'';
                what[3] = '\0';
            } else {
                static const char hex[] = "0123456789abcdef";
                memcpy(what, "byte 0x", 7);
                what[7] = hex[uc >> 4];
                what[8] = hex[uc & 15];
                what[9] = '\0';
            }
            return lex_error(lx, p, err, "unexpected character ", what);
        }
        tok->kind = k;
        lx->p = p + 1;
    }
    if (st == BO_OK && tok->kind != TOK_STRING) {
        tok->len = (uint32_t)(lx->p - tok->text);
    }
    return st;
}
