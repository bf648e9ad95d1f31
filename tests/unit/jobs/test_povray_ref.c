/* POV-Ray as a child process (jobs/povray/povray_ref.c), white-box: the parse-error
 * extraction on captured stderr text; a missing program; the timeout (a stand-in program
 * that sleeps is killed); and, with povray installed, an include found in the scene's
 * folder (the working directory) and a parse error reported with its file and line.
 * Without povray the other cases run, then the test exits 77, skipped (fails under
 * CI=true: need_povray.h). */
#include "check.h"
#include "need_povray.h"
#include "povray_ref.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char dir[256];

static void write_file(const char *name, const char *text, char *path, size_t size) {
    snprintf(path, size, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f) {
        fputs(text, f);
        CHECK_EQ(fclose(f), 0);
    }
}

static void test_parse_error_text(void) {
    char buf[256];
    const char *text = "Persistence of Vision(tm) Ray Tracer Version 3.7.0.10\n"
                       "File 'x.pov' line 3: Parse Warning: something\n"
                       "File 'err.pov' line 5: Parse Error: Mesh face index out of\n"
                       "range.\n"
                       "Fatal error in parser: Cannot parse input.\n"
                       "Render failed\n";
    CHECK(job__povray_parse_error(text, buf, sizeof buf));
    CHECK_STR_EQ(buf, "File 'err.pov' line 5: Parse Error: Mesh face index out of range.");
    const char *unwrapped = "File 'a.pov' line 2: Parse Error: Expected 'x'\n"
                            "Fatal error in parser: Cannot parse input.\n";
    CHECK(job__povray_parse_error(unwrapped, buf, sizeof buf));
    CHECK_STR_EQ(buf, "File 'a.pov' line 2: Parse Error: Expected 'x'");
    CHECK(!job__povray_parse_error("Render failed\n", buf, sizeof buf));
    CHECK_STR_EQ(buf, "");
}

static void test_missing_program(void) {
    char scene[512], out[512];
    write_file("s.pov", "#version 3.7;\n", scene, sizeof scene);
    snprintf(out, sizeof out, "%s/o.exr", dir);
    job__povray_options opt;
    job__povray_options_defaults(&opt);
    opt.program = "bvhopt-no-such-povray";
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job__povray_render(scene, out, 8, 8, &opt, &err), BO_ERR_EXTERNAL);
    CHECK_CONTAINS(err.message, "bvhopt-no-such-povray");
    remove(scene);
}

static void test_timeout_kills(void) {
    char scene[512], out[512], prog[512];
    write_file("s.pov", "#version 3.7;\n", scene, sizeof scene);
    write_file("slow.sh", "#!/bin/sh\nexec sleep 30\n", prog, sizeof prog);
    CHECK_EQ(chmod(prog, 0700), 0);
    snprintf(out, sizeof out, "%s/o.exr", dir);
    job__povray_options opt;
    job__povray_options_defaults(&opt);
    opt.program = prog;
    opt.timeout_seconds = 0.3;
    bo_error err;
    bo_error_clear(&err);
    CHECK_EQ(job__povray_render(scene, out, 8, 8, &opt, &err), BO_ERR_EXTERNAL);
    CHECK_CONTAINS(err.message, "timed out");
    remove(prog);
    remove(scene);
}

/* Set when the povray case found no povray: the test then ends skipped (or failed under
 * CI) once the other cases passed, never passed. */
static bool povray_missing;

static void test_povray_include_and_error(void) {
    if (!bo_test_find_povray(NULL, 0)) {
        povray_missing = true;
        return;
    }
    char inc[512], scene[512], bad[512], out[512];
    write_file("tri.inc", "triangle { <-1,-1,3>, <1,-1,3>, <0,1,3> pigment { rgb 1 } }\n", inc,
               sizeof inc);
    write_file("ok.pov",
               "#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\n#include \"tri.inc\"\n",
               scene, sizeof scene);
    write_file("bad.pov",
               "#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\n"
               "mesh2 { vertex_vectors { 1, <0,0,0> }\n  face_indices { 1, <0,0,5> } }\n",
               bad, sizeof bad);
    snprintf(out, sizeof out, "%s/o.exr", dir);
    CHECK_EQ(chdir("/"), 0); /* the include must be found through the working directory */
    bo_error err;
    bo_error_clear(&err);
    CHECK_OK(job__povray_render(scene, out, 16, 12, NULL, &err), &err);
    struct stat st;
    CHECK(stat(out, &st) == 0 && st.st_size > 0);
    remove(out);
    bo_error_clear(&err);
    CHECK_EQ(job__povray_render(bad, out, 16, 12, NULL, &err), BO_ERR_EXTERNAL);
    CHECK_CONTAINS(err.message, "File 'bad.pov' line 4: Parse Error:");
    CHECK(stat(out, &st) != 0);
    remove(inc);
    remove(scene);
    remove(bad);
}

int main(int argc, char **argv) {
    snprintf(dir, sizeof dir, "/tmp/bo_povref_XXXXXX");
    if (mkdtemp(dir) == NULL) {
        return 1;
    }
    static const bo_test_case cases[] = {BO_TEST(test_parse_error_text),
                                         BO_TEST(test_missing_program), BO_TEST(test_timeout_kills),
                                         BO_TEST(test_povray_include_and_error)};
    int rc = bo_test_run(argc, argv, cases, sizeof cases / sizeof cases[0]);
    if (rmdir(dir) != 0) {
        fprintf(stderr, "cannot remove %s (a test left a file behind)\n", dir);
        rc = 1;
    }
    if (rc == 0 && povray_missing) {
        rc = bo_test_without_povray("test_povray_include_and_error");
    }
    return rc;
}
