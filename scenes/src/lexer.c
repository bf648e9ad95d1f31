/* Hand-written scanner for the POV-Ray scene language (the subset in lexer.h). Hot path:
 * mesh2 data, i.e. whitespace, '<', numbers, ',' and '>': scene__lexer_vector and
 * scene__lexer_next_lt read whole plain vectors and the separators between them, with the
 * number conversion scene__lexer_next uses. */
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
    lx->begin = src;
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
    return (unsigned char)(c - '0') < 10;
}

/* ' ', '\t', '\n', '\v', '\f', '\r' (the last five are 9..13). */
static bool is_space(char c) {
    return c == ' ' || (unsigned char)(c - '\t') < 5;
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
        while (p < end && is_space(*p)) {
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

typedef enum num_result {
    NUM_OK,
    NUM_BAD_EXPONENT, /* 'e' without digits */
    NUM_TOO_LONG,     /* needs strtod and is longer than NUMBER_TEXT_MAX - 1 */
    NUM_OUT_OF_RANGE  /* beyond double precision (1e400) */
} num_result;

/* strtod of the n bytes at s: the conversion for what the fast path cannot do exactly.
 * Kept out of line so that the hot scanners stay small. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static num_result number_strtod(const char *s, size_t n, double *v) {
    char buf[NUMBER_TEXT_MAX];
    if (n >= sizeof buf) {
        return NUM_TOO_LONG;
    }
    memcpy(buf, s, n);
    buf[n] = '\0';
    errno = 0;
    *v = strtod(buf, NULL);
    if (!isfinite(*v) || (errno == ERANGE && fabs(*v) > 1.0)) {
        return NUM_OUT_OF_RANGE;
    }
    return NUM_OK;
}

#if defined(__GNUC__) && defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define SWAR_DIGITS 1
static const uint64_t pow10_u64[9] = {1,      10,      100,      1000,     10000,
                                      100000, 1000000, 10000000, 100000000};

/* Up to 8 digits at p (p + 8 <= end) in one go: their count k (the digits p[0..k) are
 * followed by a non-digit, or k == 8) with *m = *m * 10^k + their value. */
static inline unsigned digits8(const char *p, uint64_t *m) {
    uint64_t w;
    memcpy(&w, p, 8); /* p[0] in the low byte */
    uint64_t x = w ^ UINT64_C(0x3030303030303030); /* a digit byte becomes 0..9 */
    /* bit 7 of each byte >= 10 (a carry out of one can only mark bytes after it) */
    uint64_t t = ((x + UINT64_C(0x7676767676767676)) | x) & UINT64_C(0x8080808080808080);
    unsigned k = t ? (unsigned)__builtin_ctzll(t) >> 3 : 8;
    if (k == 0) {
        return 0;
    }
    /* the k digits as the last ones of an 8-digit number (leading zeros), then the
     * multiply-and-add conversion of 8 digits (Lemire) */
    uint64_t d = x << (8 * (8 - k));
    d = d * 10 + (d >> 8);
    d = ((d & UINT64_C(0x000000FF000000FF)) * (100 + (UINT64_C(1000000) << 32)) +
         ((d >> 16) & UINT64_C(0x000000FF000000FF)) * (1 + (UINT64_C(10000) << 32))) >>
        32;
    *m = *m * pow10_u64[k] + d;
    return k;
}
#endif

/* The digits from p: *m = *m * 10 + digit for each (wrapping past 19 digits, where the
 * caller does not use m); returns the end of the run. */
static inline const char *scan_digits(const char *p, const char *end, uint64_t *m) {
#if defined(SWAR_DIGITS)
    while (end - p >= 8) {
        unsigned k = digits8(p, m);
        p += k;
        if (k < 8) {
            return p;
        }
    }
#endif
    for (; p < end; ++p) {
        unsigned d = (unsigned char)*p - (unsigned)'0';
        if (d > 9) {
            break;
        }
        *m = *m * 10 + d;
    }
    return p;
}

/* The exponent at p ('e' or 'E'): adds its value to *exp10 and returns its end, or NULL
 * when it has no digits. */
static inline const char *scan_exponent(const char *p, const char *end, int *exp10) {
    const char *e = p + 1;
    bool neg = false;
    if (e < end && (*e == '+' || *e == '-')) {
        neg = *e == '-';
        ++e;
    }
    if (e >= end || !is_digit(*e)) {
        return NULL;
    }
    int ev = 0;
    while (e < end && is_digit(*e)) {
        if (ev < 100000) {
            ev = ev * 10 + (*e - '0');
        }
        ++e;
    }
    *exp10 += neg ? -ev : ev;
    return e;
}

/* The value of the literal [s, p) with significand m (its first 19 significant digits)
 * times 10^exp10; `slow` when digits were left out of m. Clinger's fast path is exact
 * when m fits in 53 bits and the power of ten is exact; strtod otherwise. */
static inline num_result number_value(const char *s, const char *p, uint64_t m, int exp10,
                                      bool slow, double *v) {
    if (!slow && m <= (UINT64_C(1) << 53) && exp10 >= -22 && exp10 <= 22) {
        *v = exp10 < 0 ? (double)m / pow10_exact[-exp10] : (double)m * pow10_exact[exp10];
        return NUM_OK;
    }
    if (m == 0 && !slow) {
        *v = 0.0;
        return NUM_OK;
    }
    return number_strtod(s, (size_t)(p - s), v);
}

/* number_convert for a literal of more than 19 digits: only the first 19 significant
 * ones (leading zeros do not count) go into the significand. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static num_result number_convert_long(const char *s, const char *end, double *v,
                                      const char **stop) {
    const char *p = s;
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
        p = scan_exponent(p, end, &exp10);
        if (!p) {
            return NUM_BAD_EXPONENT;
        }
    }
    *stop = p;
    return number_value(s, p, m, exp10, slow, v);
}

/* The number literal at s (a digit, or '.' and a digit) up to end: digits, optional
 * fraction, optional exponent. *stop gets the end of the literal (unset for
 * NUM_BAD_EXPONENT). The one conversion of the lexer: scan_number and
 * scene__lexer_vector both use it, so both give the same doubles. With at most 19 digits
 * every digit is significant, so the loops need no count (number_convert_long has it). */
static inline num_result number_convert(const char *s, const char *end, double *v,
                                        const char **stop) {
    const char *p = s;
    uint64_t m = 0; /* wraps beyond 19 digits: then unused */
    p = scan_digits(p, end, &m);
    size_t n_digits = (size_t)(p - s);
    int exp10 = 0;
    if (p < end && *p == '.') {
        const char *frac = ++p;
        p = scan_digits(p, end, &m);
        n_digits += (size_t)(p - frac);
        exp10 = -(int)(p - frac);
    }
    if (n_digits > 19) {
        return number_convert_long(s, end, v, stop);
    }
    if (p < end && (*p == 'e' || *p == 'E')) {
        p = scan_exponent(p, end, &exp10);
        if (!p) {
            return NUM_BAD_EXPONENT;
        }
    }
    *stop = p;
    return number_value(s, p, m, exp10, false, v);
}

static bo_status scan_number(lexer *lx, token *tok, bo_error *err) {
    const char *s = lx->p, *p = s;
    double v = 0.0;
    switch (number_convert(s, lx->end, &v, &p)) {
        case NUM_OK: break;
        case NUM_BAD_EXPONENT:
            return lex_error(lx, s, err, "malformed number: exponent has no digits", "");
        case NUM_TOO_LONG: return lex_error(lx, s, err, "number literal too long", "");
        case NUM_OUT_OF_RANGE: {
            size_t n = (size_t)(p - s);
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

/* A number literal starts at p: a digit, or '.' and a digit (scene__lexer_next's rule). */
static bool starts_number(const char *p, const char *end) {
    return p < end && (is_digit(*p) || (*p == '.' && p + 1 < end && is_digit(p[1])));
}

bool scene__lexer_vector(lexer *lx, double out[5], uint32_t *n_out) {
    const char *p = lx->p, *end = lx->end;
    const char *line_start = lx->line_start;
    uint32_t line = lx->line;
    for (uint32_t n = 0; n < 5; ++n) {
        /* blanks and sign tokens, each '-' negating as the expression parser does */
        bool neg = false;
        while (!starts_number(p, end)) {
            if (p >= end) {
                return false;
            }
            if (*p == '-' || *p == '+') {
                neg ^= *p == '-';
            } else if (!is_space(*p)) {
                return false;
            } else if (*p == '\n') {
                ++line;
                line_start = p + 1;
            }
            ++p;
        }
        double v;
        if (number_convert(p, end, &v, &p) != NUM_OK) {
            return false;
        }
        out[n] = neg ? -v : v;
        /* blanks, then ',' or (after two components or more) the closing '>' */
        for (;; ++p) {
            if (p >= end) {
                return false;
            }
            if (*p == ',') {
                break;
            }
            if (*p == '>' && n >= 1) {
                lx->p = p + 1;
                lx->line = line;
                lx->line_start = line_start;
                *n_out = n + 1;
                return true;
            }
            if (!is_space(*p)) {
                return false;
            }
            if (*p == '\n') {
                ++line;
                line_start = p + 1;
            }
        }
        ++p;
    }
    return false; /* a sixth component: the parser reports it */
}

bool scene__lexer_next_lt(lexer *lx, token *tok) {
    const char *p = lx->p, *end = lx->end;
    const char *line_start = lx->line_start;
    uint32_t line = lx->line;
    bool comma = false;
    for (;; ++p) {
        if (p >= end) {
            return false;
        }
        if (*p == '<') {
            break;
        }
        if (*p == ',' && !comma) {
            comma = true;
            continue;
        }
        if (!is_space(*p)) {
            return false;
        }
        if (*p == '\n') {
            ++line;
            line_start = p + 1;
        }
    }
    /* the token scene__lexer_next gives for this '<' */
    tok->kind = TOK_LT;
    tok->id = 0;
    tok->text = p;
    tok->len = 1;
    tok->line = line;
    tok->col = (uint32_t)(p - line_start) + 1;
    tok->file = lx->file;
    tok->num = 0.0;
    lx->p = p + 1;
    lx->line = line;
    lx->line_start = line_start;
    return true;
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

/* The end of the buffer, at lx->p: a file's last newline belongs to its last line, so an
 * error at the end ("found end of file") names a line the file has. */
static void place_eof(const lexer *lx, token *tok) {
    const char *p = lx->p;
    if (p != lx->line_start || p == lx->begin) {
        return; /* no final newline, or an empty buffer: the position is right as is */
    }
    const char *nl = p - 1, *text_end = nl;
    if (text_end > lx->begin && text_end[-1] == '\r') {
        --text_end; /* CRLF: the '\r' is part of the line break, not of the line */
    }
    const char *start = nl;
    while (start > lx->begin && start[-1] != '\n') {
        --start;
    }
    tok->line = lx->line - 1;
    tok->col = (uint32_t)(text_end - start) + 1;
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
        place_eof(lx, tok);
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
