# Writes OUT, a C file holding the bytes of IN as svc_openapi_yaml[] (NUL-terminated)
# and its length, so the daemon serves the spec it was built with.
file(READ "${IN}" hex HEX)
string(LENGTH "${hex}" n_hex)
math(EXPR n "${n_hex} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
string(REGEX REPLACE "((0x[0-9a-f][0-9a-f],){16})" "\\1\n" bytes "${bytes}")
file(WRITE "${OUT}.tmp" "/* Generated from service/openapi.yaml by service/embed.cmake. */\n"
    "#include <stddef.h>\n"
    "extern const unsigned char svc_openapi_yaml[];\n"
    "extern const size_t svc_openapi_yaml_len;\n"
    "const unsigned char svc_openapi_yaml[] = {\n${bytes}0x00};\n"
    "const size_t svc_openapi_yaml_len = ${n};\n")
file(RENAME "${OUT}.tmp" "${OUT}")
