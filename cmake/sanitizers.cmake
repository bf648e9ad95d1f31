# BO_SANITIZE=address,undefined or thread: applied to every target in the tree.
if(BO_SANITIZE)
    set(_bo_san -fsanitize=${BO_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
    add_compile_options(${_bo_san})
    add_link_options(${_bo_san})
endif()
