# Writes OUT, a C file holding the dashboard's files (NAMES, comma-separated, in DIR) as
# the svc_ui_files[] table of service/src/svc_ui.h, so that bvhoptd serves the pages it
# was built with and needs no install path for them.
string(REPLACE "," ";" names "${NAMES}")
set(body "")
set(table "")
set(i 0)
foreach(name IN LISTS names)
    file(READ "${DIR}/${name}" hex HEX)
    string(LENGTH "${hex}" n_hex)
    math(EXPR n "${n_hex} / 2")
    string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
    string(REGEX REPLACE "((0x[0-9a-f][0-9a-f],){16})" "\\1\n" bytes "${bytes}")
    string(APPEND body "static const unsigned char f${i}[] = {\n${bytes}0x00};\n")
    string(APPEND table "    {\"${name}\", f${i}, ${n}},\n")
    math(EXPR i "${i} + 1")
endforeach()
file(WRITE "${OUT}.tmp" "/* Generated from service/ui/ by service/ui/embed_ui.cmake. */\n"
    "#include \"svc_ui.h\"\n\n"
    "${body}\n"
    "const svc_ui_file svc_ui_files[] = {\n${table}};\n"
    "const size_t svc_ui_n_files = ${i};\n")
file(RENAME "${OUT}.tmp" "${OUT}")
