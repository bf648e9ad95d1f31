/* POV-Ray renders what `bvhopt convert` writes: the bunny with normals at 64 x 48, with
 * the reference command of povray-reference.md section 1 (an empty POVINI file, EXR
 * output, no display, one thread, quiet streams). Exit status 0 and an output image.
 * Skips (77) when povray is not on PATH, or fails under CI=true (need_povray.h). */
#include "check.h"
#include "cli_run.h"
#include "need_povray.h"

#include <sys/stat.h>

/* The environment with POVINI=ini (replacing any POVINI). Entries borrowed from
 * environ; the array is owned by the caller. */
static char **env_with_povini(char *povini) {
    size_t n = 0;
    while (environ[n]) {
        ++n;
    }
    char **env = calloc(n + 2, sizeof *env);
    size_t k = 0;
    for (size_t i = 0; env && i < n; ++i) {
        if (strncmp(environ[i], "POVINI=", 7) != 0) {
            env[k++] = environ[i];
        }
    }
    if (env) {
        env[k] = povini;
    }
    return env;
}

static void test_povray_renders_converted_scene(const char *povray) {
    char scene_path[600], ini[600], image[600], log[600], povini[700];
    snprintf(scene_path, sizeof scene_path, "%s/bunny.pov", tmp_dir);
    snprintf(ini, sizeof ini, "%s/empty.ini", tmp_dir);
    snprintf(image, sizeof image, "%s/bunny.exr", tmp_dir);
    snprintf(log, sizeof log, "%s/povray.log", tmp_dir);
    snprintf(povini, sizeof povini, "POVINI=%s", ini);
    const char *conv[] = {"convert", bunny, "-o",       scene_path, "--normals",
                          "--width", "64",  "--height", "48",       NULL};
    run_result r = run_bvhopt(conv);
    CHECK_EQ(r.status, 0);
    run_free(&r);
    write_tmp("empty.ini", "", ini, sizeof ini); /* a real regular file, not /dev/null */

    char in_arg[700], out_arg[700];
    snprintf(in_arg, sizeof in_arg, "+I%s", scene_path);
    snprintf(out_arg, sizeof out_arg, "+O%s", image);
    char *argv[] = {(char *)povray, in_arg, out_arg, "+FE", "+W64", "+H48", "-A", "+Q9",
                    "-UA",          "-D",   "+WT1",  "-GR", "-GS",  NULL,   NULL};
    /* The include folder the empty ini no longer names (Debian's), when there is one. */
    static char lib_arg[] = "+L/usr/share/povray-3.7/include";
    struct stat lib_st;
    if (stat(lib_arg + 2, &lib_st) == 0 && S_ISDIR(lib_st.st_mode)) {
        argv[13] = lib_arg;
    }
    /* POV-Ray resolves includes and may only write in its working folder (povray.conf):
     * run it in the scene's folder. Every path here is absolute. */
    CHECK_EQ(chdir(tmp_dir), 0);
    char **env = env_with_povini(povini);
    CHECK(env != NULL);
    posix_spawn_file_actions_t fa;
    CHECK_EQ(posix_spawn_file_actions_init(&fa), 0);
    CHECK_EQ(posix_spawn_file_actions_addopen(&fa, 1, log, O_WRONLY | O_CREAT | O_TRUNC, 0600), 0);
    CHECK_EQ(posix_spawn_file_actions_addopen(&fa, 2, log, O_WRONLY | O_APPEND, 0600), 0);
    pid_t pid = 0;
    int rc = env ? posix_spawn(&pid, povray, &fa, NULL, argv, env) : -1;
    posix_spawn_file_actions_destroy(&fa);
    CHECK_EQ(rc, 0);
    int status = -1;
    if (rc == 0) {
        int wstatus = 0;
        CHECK_EQ(waitpid(pid, &wstatus, 0), pid);
        status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
    }
    CHECK_EQ(status, 0);
    struct stat st;
    CHECK(stat(image, &st) == 0 && st.st_size > 0);
    if (status != 0) {
        char *text = slurp(log);
        fprintf(stderr, "povray output:\n%s\n", text ? text : "");
        free(text);
    }
    free(env);
    remove(image);
    remove(log);
    remove(ini);
    remove(scene_path);
}

int main(void) {
    char povray[4096];
    if (!bo_test_find_povray(povray, sizeof povray)) {
        return bo_test_without_povray("rendering a converted scene");
    }
    if (!cli_run_setup()) {
        return 1;
    }
    test_povray_renders_converted_scene(povray);
    cli_run_teardown();
    return bo_test_failures ? 1 : 0;
}
