# Run the built bvhopt program as a child process and check its output, JSON included
# (helpers in cli_run.h). bvhopt_core only for check.h, which includes core/status.h;
# the scene tests also read what bvhopt wrote with the parser (bvhopt_scenes).
foreach(t cli cli_optimize cli_check cli_convert cli_generate cli_bvh)
    bo_add_test(test_jobs_${t} SOURCES test_${t}.c LIBS bvhopt_scenes PkgConfig::BO_JANSSON
        LABELS integration TIMEOUT 120)
    # posix_spawn, waitpid and mkdtemp are POSIX.
    target_compile_definitions(test_jobs_${t} PRIVATE _POSIX_C_SOURCE=200809L
        BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
    add_dependencies(test_jobs_${t} bvhopt)
endforeach()

# Tests labelled needs_povray exit 77 (skipped: bo_add_test sets SKIP_RETURN_CODE 77) when
# povray is not on PATH, and fail then when CI=true (need_povray.h).
# POV-Ray renders a converted scene.
bo_add_test(test_jobs_cli_convert_povray SOURCES test_cli_convert_povray.c
    LIBS bvhopt_core PkgConfig::BO_JANSSON LABELS integration needs_povray TIMEOUT 120)
target_compile_definitions(test_jobs_cli_convert_povray PRIVATE _POSIX_C_SOURCE=200809L
    BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
add_dependencies(test_jobs_cli_convert_povray bvhopt)

# The section 9 image metric and the half rounding: white-box, on synthetic images.
bo_add_test(test_jobs_compare SOURCES test_compare.c LIBS bvhopt_jobs LABELS unit TIMEOUT 60)
target_include_directories(test_jobs_compare PRIVATE ${BO_JOBS_PRIVATE_DIRS})
# The heat map of diff.png, on single pixels.
bo_add_test(test_jobs_compare_png SOURCES test_compare_png.c LIBS bvhopt_jobs LABELS unit
    TIMEOUT 60)
target_include_directories(test_jobs_compare_png PRIVATE ${BO_JOBS_PRIVATE_DIRS})

# bvhopt render against POV-Ray references rendered during the run (section 9 metric),
# thread counts 1 and 2 and the optimized tree giving the same image. One executable,
# one test per scene; each exits 77 (skipped) without povray.
bo_add_test(test_jobs_cli_render SOURCES test_cli_render.c LIBS bvhopt_core
    PkgConfig::BO_JANSSON LABELS integration needs_povray TIMEOUT 120
    ARGS file ${CMAKE_SOURCE_DIR}/scenes/files/a_flat_mesh2_shadows.pov)
target_compile_definitions(test_jobs_cli_render PRIVATE _POSIX_C_SOURCE=200809L
    BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
add_dependencies(test_jobs_cli_render bvhopt)
set(bo_render_cases
    "b_smooth_triangles|file|${CMAKE_SOURCE_DIR}/scenes/files/b_smooth_triangles.pov"
    "c_two_lights_transforms|file|${CMAKE_SOURCE_DIR}/scenes/files/c_two_lights_transforms.pov"
    "demo_gem_trio|file|${CMAKE_SOURCE_DIR}/scenes/files/demo_gem_trio.pov"
    "demo_smooth_torus|file|${CMAKE_SOURCE_DIR}/scenes/files/demo_smooth_torus.pov"
    "demo_spiral_stairs|file|${CMAKE_SOURCE_DIR}/scenes/files/demo_spiral_stairs.pov"
    "render_no_shadow_lights|file|${CMAKE_SOURCE_DIR}/scenes/files/render_no_shadow_lights.pov"
    "gen_room|generate|room"
    "gen_hairball|generate|hairball"
    "gen_coplanar|generate|coplanar"
    "gen_axis|generate|axis"
    "lucy_100k|convert|${BO_SHARED_DIR}/scenes/lucy_100k.obj.gz")
# POV-Ray's rules that stiff scenes showed (tests/fidelity: MAX_DISTANCE, DEPTH_TOLERANCE
# in a scaled mesh's space, mm contact shadows, dropped smooth triangles, deep unions,
# smooth-triangle normals through a shear, not renormalized).
foreach(f max_distance scaled_mesh_depth contact_mm smooth_straddle deep_union smooth_shear)
    list(APPEND bo_render_cases "fid_${f}|file|${CMAKE_SOURCE_DIR}/tests/fidelity/${f}.pov")
endforeach()
# The explaining verdict (far: artefacts explained; a real difference stays unexplained)
# and --inspect.
bo_add_test(test_jobs_cli_render_explain SOURCES test_cli_render_explain.c LIBS bvhopt_core
    PkgConfig::BO_JANSSON LABELS integration needs_povray TIMEOUT 180)
target_compile_definitions(test_jobs_cli_render_explain PRIVATE _POSIX_C_SOURCE=200809L
    BO_BVHOPT_PATH="$<TARGET_FILE:bvhopt>")
add_dependencies(test_jobs_cli_render_explain bvhopt)
set_tests_properties(test_jobs_cli_render_explain PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME test_jobs_cli_render_usage COMMAND test_jobs_cli_render usage)
set_tests_properties(test_jobs_cli_render_usage PROPERTIES TIMEOUT 60 LABELS integration)
foreach(c ${bo_render_cases})
    string(REPLACE "|" ";" parts "${c}")
    list(GET parts 0 case_name)
    list(GET parts 1 case_kind)
    list(GET parts 2 case_arg)
    add_test(NAME test_jobs_cli_render_${case_name}
        COMMAND test_jobs_cli_render ${case_kind} ${case_arg})
    set(case_labels integration needs_povray)
    if(case_kind STREQUAL "convert")
        list(APPEND case_labels needs_shared)
    endif()
    set_tests_properties(test_jobs_cli_render_${case_name} PROPERTIES TIMEOUT 600
        SKIP_RETURN_CODE 77 LABELS "${case_labels}")
endforeach()

# The generated corpus (the "gen" mode: watertight and --intersect povray against one
# POV-Ray image, 320x240, 2 threads, one render each): every kind of bvhopt generate but
# random (bench/fidelity_random.py runs that one) at two seeds and/or sizes; far is at
# 1e5 from the origin, far6 at 1e6. KIND|SEED|SIZE.
set(bo_render_gen_cases
    room|1|24 room|2|48 far|1|16 far|2|32 far6|1|16 far6|2|32
    slivers|1|2000 slivers|2|5000 coplanar|1|500 coplanar|2|2000
    hairball|1|5000 hairball|2|20000 axis|1|8 axis|1|32
    contact|1|12 contact|2|40 nearlight|1|16 nearlight|2|4
    sharedvert|1|24 sharedvert|2|48 scaledclose|1|8 scaledclose|2|32
    coplanarcolor|1|24 coplanarcolor|2|60 smoothnormals|1|12 smoothnormals|2|24
    distant|1|2 distant|2|8 deepunion|1|120 deepunion|2|180)
foreach(c ${bo_render_gen_cases})
    string(REPLACE "|" ";" parts "${c}")
    list(GET parts 0 gen_kind)
    list(GET parts 1 gen_seed)
    list(GET parts 2 gen_size)
    set(gen_name test_jobs_cli_render_gen_${gen_kind}_s${gen_seed}_n${gen_size})
    add_test(NAME ${gen_name}
        COMMAND test_jobs_cli_render gen ${gen_kind} ${gen_seed} ${gen_size})
    set_tests_properties(${gen_name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
        LABELS "integration;needs_povray")
endforeach()

# POV-Ray as a child process: parse-error extraction, missing program, timeout, and (with
# povray installed) the working directory and a reported parse error. White-box. Without
# povray the other cases run and the test ends skipped.
bo_add_test(test_jobs_povray_ref SOURCES test_povray_ref.c LIBS bvhopt_jobs
    LABELS integration needs_povray TIMEOUT 60)
target_include_directories(test_jobs_povray_ref PRIVATE ${BO_JOBS_PRIVATE_DIRS})
target_compile_definitions(test_jobs_povray_ref PRIVATE _POSIX_C_SOURCE=200809L)
# POV-Ray never outlives its run: cancel and timeout kill its whole process group, exec
# failures are reported, the pid file is written and removed, the child starts clean, and
# it dies with a crashed parent. Stand-in shell scripts: no povray needed. White-box.
bo_add_test(test_jobs_povray_cancel SOURCES test_povray_cancel.c LIBS bvhopt_jobs
    LABELS integration TIMEOUT 60)
target_include_directories(test_jobs_povray_cancel PRIVATE ${BO_JOBS_PRIVATE_DIRS})
target_compile_definitions(test_jobs_povray_cancel PRIVATE _POSIX_C_SOURCE=200809L)

# The durable job store, one executable per concern (shared helpers in store_test_db.h and
# store_test_util.h):
# - test_job_store: the queue's semantics: state machine, claim order, idempotency, limits,
#   id validation, artifacts, counts, pagination, versions, batches;
# - test_job_store_lease: leases between two nodes, recovery (attempts, drain, renewal), and
#   the node lock that keeps two daemons of one node apart;
# - test_job_store_concurrency: several connections at once: claims, listing while others
#   submit, opening a new database (threads);
# - test_job_store_backend: each back end's own: SQLite's WAL mode, schema version and the
#   migration of a version-1 file; PostgreSQL's schema table, a dropped connection, its
#   timeouts and a lost COMMIT reply; no password shown by a failed open, no misspelt
#   postgresql:// location taken for a file;
# - test_job_store_retention: which ended jobs still hold files, their expiry mark, and
#   whether a kept job names an uploaded scene.
# Each test NAME runs on SQLite; NAME_postgres runs the same executable on PostgreSQL (below).
find_package(SQLite3 REQUIRED)
set(bo_job_store_tests test_job_store test_job_store_lease test_job_store_concurrency
    test_job_store_backend test_job_store_retention)
foreach(t ${bo_job_store_tests})
    set(bo_job_store_labels_${t} unit)
    if(t STREQUAL "test_job_store_concurrency")
        # The test-tsan step (ctest -L threads) runs it too.
        list(APPEND bo_job_store_labels_${t} threads)
    endif()
    bo_add_test(${t} SOURCES ${t}.c LIBS bvhopt_jobs SQLite::SQLite3
        LABELS ${bo_job_store_labels_${t}} TIMEOUT 120)
    target_compile_definitions(${t} PRIVATE _POSIX_C_SOURCE=200809L)
    if(BO_LIBPQ_FOUND)
        # libpq only for the test's own set-up (a database per process, emptying it).
        target_link_libraries(${t} PRIVATE PkgConfig::BO_LIBPQ)
        target_compile_definitions(${t} PRIVATE BO_TEST_HAVE_LIBPQ)
    endif()
endforeach()
target_compile_definitions(test_job_store_backend PRIVATE
    BO_JOBS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
if(BO_LIBPQ_FOUND)
    # White-box: the PostgreSQL back end's connection (its session settings, a lost COMMIT).
    target_include_directories(test_job_store_backend PRIVATE ${BO_JOBS_PRIVATE_DIRS}
        ${CMAKE_SOURCE_DIR}/jobs/store/postgresql)
endif()

# Tests labelled postgres run against a throw-away PostgreSQL cluster (Unix socket only, in
# the build folder) that the fixture "pg" starts and stops around them; they read its URI
# from pg-fixture/url and exit 77 (skipped) without it, as the fixture does without the
# server binaries (postgresql in .ci/packages.txt), unless CI=true. As root the server runs
# as the postgres user (tests/harness/pg_cluster.py).
find_package(Python3 COMPONENTS Interpreter QUIET)
set(_bo_pg_python python3)
if(Python3_Interpreter_FOUND)
    set(_bo_pg_python ${Python3_EXECUTABLE})
endif()
set(BO_PG_FIXTURE_DIR ${CMAKE_BINARY_DIR}/pg-fixture)
add_test(NAME pg_cluster_start COMMAND ${_bo_pg_python}
    ${CMAKE_SOURCE_DIR}/tests/harness/pg_cluster.py start ${BO_PG_FIXTURE_DIR})
set_tests_properties(pg_cluster_start PROPERTIES FIXTURES_SETUP pg SKIP_RETURN_CODE 77
    TIMEOUT 120 LABELS postgres)
add_test(NAME pg_cluster_stop COMMAND ${_bo_pg_python}
    ${CMAKE_SOURCE_DIR}/tests/harness/pg_cluster.py stop ${BO_PG_FIXTURE_DIR})
set_tests_properties(pg_cluster_stop PROPERTIES FIXTURES_CLEANUP pg TIMEOUT 60 LABELS postgres)
# Each job store test again, on PostgreSQL: test_job_store_postgres and so on. With the
# threads label the test-tsan step runs it too, and CTest adds the fixture.
foreach(t ${bo_job_store_tests})
    add_test(NAME ${t}_postgres COMMAND ${t} --store-url-file ${BO_PG_FIXTURE_DIR}/url)
    set_tests_properties(${t}_postgres PROPERTIES FIXTURES_REQUIRED pg SKIP_RETURN_CODE 77
        TIMEOUT 180 LABELS "${bo_job_store_labels_${t}};postgres")
endforeach()
# Recovery after SIGKILL of a child holding claims or inside a write transaction.
bo_add_test(test_job_store_crash SOURCES test_job_store_crash.c LIBS bvhopt_jobs
    SQLite::SQLite3 LABELS unit TIMEOUT 120)
target_compile_definitions(test_job_store_crash PRIVATE _POSIX_C_SOURCE=200809L)

# Uploaded scenes and SHA-256.
include(upload_tests.cmake)
# Batches and their verdicts.
include(batch_tests.cmake)

# The job spec (JSON, query parameters, canonical form) and the job pipeline (phases run
# or skipped with reasons, limits, cancel, wall time, artifacts published whole).
bo_add_test(test_job_spec SOURCES test_job_spec.c LIBS bvhopt_jobs LABELS unit TIMEOUT 60)
bo_add_test(test_job_pipeline SOURCES test_job_pipeline.c LIBS bvhopt_jobs PkgConfig::BO_JANSSON
    LABELS integration needs_povray threads TIMEOUT 180)
target_compile_definitions(test_job_pipeline PRIVATE _POSIX_C_SOURCE=200809L)
target_include_directories(test_job_pipeline PRIVATE ${BO_JOBS_PRIVATE_DIRS})
# The job's own rays in a job: both trees priced, the cheaper traced, checkpoints in the
# convergence series, one image for every objective.
bo_add_test(test_job_rays SOURCES test_job_rays.c LIBS bvhopt_jobs PkgConfig::BO_JANSSON
    LABELS integration TIMEOUT 180)
target_compile_definitions(test_job_rays PRIVATE _POSIX_C_SOURCE=200809L)
target_include_directories(test_job_rays PRIVATE ${BO_JOBS_PRIVATE_DIRS})
# The tree as a job artifact (artifacts.bvh_bin -> bvh.bin), read back over the scene.
bo_add_test(test_job_bvh SOURCES test_job_bvh.c LIBS bvhopt_jobs PkgConfig::BO_JANSSON
    LABELS integration TIMEOUT 120)
target_compile_definitions(test_job_bvh PRIVATE _POSIX_C_SOURCE=200809L)
target_include_directories(test_job_bvh PRIVATE ${BO_JOBS_PRIVATE_DIRS})

# bvhopt's progress line on a terminal (a pty), Ctrl-C (SIGINT: exit 130, stop reason
# "interrupted", -o still written; a second SIGINT kills; batch stops without writing its
# summary), no progress output without a terminal, and every command's own --help
# naming every option its parser takes (test_cli_progress.py).
find_package(Python3 COMPONENTS Interpreter QUIET)
set(_bo_progress_python python3)
if(Python3_Interpreter_FOUND)
    set(_bo_progress_python ${Python3_EXECUTABLE})
endif()
foreach(what interrupt kill batch quiet help)
    add_test(NAME test_jobs_cli_progress_${what} COMMAND ${_bo_progress_python}
        ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_progress.py --bvhopt $<TARGET_FILE:bvhopt>
        --source ${CMAKE_SOURCE_DIR} ${what})
    set_tests_properties(test_jobs_cli_progress_${what} PROPERTIES TIMEOUT 120
        LABELS integration)
endforeach()
