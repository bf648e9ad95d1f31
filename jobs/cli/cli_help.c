/* The per-command help texts of bvhopt (cli_help.h). Each names every option its
 * command's parser takes; tests/unit/jobs/test_cli_help.py checks that against the
 * parsers, so a new option needs its line here. */
#include "cli_help.h"

#include <stddef.h>
#include <string.h>

/* The tree options build, optimize and render share (job__cli_build_option). */
#define TREE_OPTIONS                                                                               \
    "  --builder NAME   median (spatial median), sweep (full-sweep SAH) or binned (binned\n"       \
    "                   SAH)\n"                                                                    \
    "  --bins N         bins for --builder binned, 2..256 (default 32)\n"                          \
    "  --collapse       SAH-collapse subtrees into multi-triangle leaves after building\n"         \
    "  --max-leaf N     largest leaf the collapse may make, 1..65536 (default 8)\n"                \
    "  --ct X, --ci Y   SAH traversal and intersection costs (default 3 and 2)\n"

/* -L and --confine (job__cli_library_option). */
#define LIBRARY_OPTIONS                                                                            \
    "  -L DIR           also search DIR for #include files (after the scene's folder;\n"           \
    "                   repeatable, in order; only for a .pov scene)\n"                            \
    "  --confine        read includes only from the scene's own folder, as bvhoptd does:\n"        \
    "                   an absolute name, '..' or a symlink out is an error at the\n"              \
    "                   #include (for scenes you did not write; not with -L)\n"

/* The optimizer's options (job__cli_optimizer_option), for optimize and render. */
#define OPTIMIZER_OPTIONS                                                                          \
    "  --select NAME    how batches are picked: combined (default; M_sum * M_min * M_area),\n"     \
    "                   area (largest surface area) or random\n"                                   \
    "  --batch F        share of the inner nodes per batch, in (0, 1] (default 0.01)\n"            \
    "  --converge N     stop after N batches without a new best cost; 0 = off, which needs\n"      \
    "                   --time-limit or --max-batches (default 20)\n"                              \
    "  --random-after N switch to random selection after N batches without a new best;\n"          \
    "                   0 = never (default 5)\n"                                                   \
    "  --time-limit S   stop after S seconds; 0 = no limit (default)\n"                            \
    "  --max-batches N  stop after N batches; 0 = no limit (default)\n"                            \
    "  --target-cost C  stop once the SAH cost is at or below C\n"                                 \
    "  --seed N         seed of the random selection (default 1); same seed, same tree\n"

#define PROGRESS_NOTE                                                                              \
    "\n"                                                                                           \
    "Progress: while it runs, a line on stderr shows the phase, the optimizer's cost and\n"        \
    "its reduction so far, the elapsed time and the time left (\"?\" when unknown); only\n"        \
    "when stderr is a terminal. Ctrl-C stops the run at its next check"

static const char *const check_help[] = {
    "Parses a POV-Ray scene (the subset bvhopt reads) and prints a summary: meshes by\n"
    "kind, triangles, vertices, the resolved camera and lights, and any warnings; or the\n"
    "scene's first error as file:line:column.\n"
    "\n"
    "options:\n" LIBRARY_OPTIONS
    "  --json           print one JSON object: counts, the resolved camera, warnings\n",
    NULL,
};

static const char *const build_help[] = {
    "Reads a mesh or a .pov scene, builds a BVH with one triangle per leaf (optionally\n"
    "SAH-collapsed), validates it and reports its shape and SAH cost.\n"
    "\n"
    "options:\n" TREE_OPTIONS
    "  --repeat N       build N times from scratch and report the median build time\n"
    "  --threads N      build on N threads, 1..64 (default 1); the tree is the same for\n"
    "                   any N\n"
    "  -o FILE          also write the tree to FILE (a .bvh tree file, written to a\n"
    "                   temporary name and renamed), to start optimize from or render with\n"
    "  --json           print one JSON object instead of the text report\n" LIBRARY_OPTIONS,
    NULL,
};

static const char *const optimize_help[] = {
    "Builds a BVH (or reads one with --start), improves it with the insertion optimizer\n"
    "(Bittner et al. 2013), optionally SAH-collapses it, validates it and reports the SAH\n"
    "cost before and after, the stop reason and the cost over time.\n"
    "\n"
    "options (--builder and --bins choose the start tree):\n" TREE_OPTIONS OPTIMIZER_OPTIONS,
    "  --collapse       with the optimizer: it also tracks the collapsed cost of every\n"
    "                   batch, --target-cost is compared with it, the tree with\n"
    "                   the best collapsed cost is the one kept, and the reported costs are\n"
    "                   collapsed costs (before = the built tree, collapsed)\n"
    "  --trace FILE     write every batch (batch,seconds,cost,best_cost,collapsed_cost,\n"
    "                   nodes_moved) as CSV, or as a JSON array for a .json name\n"
    "  --parallel       the batch-parallel optimizer: each batch's searches run on the\n"
    "                   tree as it was at the batch's start, then the moves are applied in\n"
    "                   order (a conflicting one is searched again); not the default\n"
    "  --threads N      threads for it, 1..64 (default 1); N >= 2 implies --parallel. The\n"
    "                   tree never depends on N: --parallel --threads 1 and --threads 2 give\n"
    "                   the same result (the sequential default gives another)\n"
    "  --start FILE     start from the tree in FILE (a .bvh tree file, e.g. from build -o\n"
    "                   or an earlier optimize -o) instead of building one\n"
    "  -o FILE          write the optimized tree to FILE (a .bvh tree file, written to a\n"
    "                   temporary name and renamed)\n"
    "  --json           the report as one JSON object, with a trace of at most 300 points\n"
    "                   (stop_reason, sah_cost_before, sah_cost_after, ...)\n" LIBRARY_OPTIONS
        PROGRESS_NOTE " (Ctrl-C again kills): the best tree so far is\n"
    "reported and written as usual, with stop reason \"interrupted\", and "
    "the exit\n"
    "status is 130.\n",
    NULL,
};

static const char *const main_help[] = {
    "The main job, through the whole pipeline the service runs: parse, build (sweep SAH),\n"
    "optimize (at most 10 s), collapse (max 8), render 640 x 480, write image.exr and\n"
    "preview.png, render the POV-Ray reference, compare, and write report.json and\n"
    "convergence.json.\n"
    "\n"
    "options:\n"
    "  --scene FILE     a .pov scene, or a mesh (framed as convert does); default:\n"
    "                   " BO_BUNDLED_SCENE "\n"
    "  --out DIR        the folder for the artifacts\n"
    "  --reference R    povray (render the POV-Ray reference and compare) or "
    "none\n" LIBRARY_OPTIONS,
    NULL,
};

static const char *const convert_help[] = {
    "Writes a mesh (OBJ, PLY, glTF, ... ; gzipped too) as a POV-Ray scene: one mesh2, a\n"
    "camera framing it and one light.\n"
    "\n"
    "options:\n"
    "  -o SCENE.pov     the scene to write (written to SCENE.pov.tmp, then renamed)\n"
    "  --normals        add area-weighted vertex normals (smooth shading)\n"
    "  --width W, --height H  the image the camera is framed for (default 640 x "
    "480)\n" LIBRARY_OPTIONS,
    NULL,
};

static const char *const generate_help[] = {
    "Writes a stiff test scene. Kinds: room, far, far6, slivers, coplanar, hairball, axis,\n"
    "contact, nearlight, sharedvert, scaledclose, coplanarcolor, smoothnormals, distant,\n"
    "deepunion, random (far is at 1e5 from the origin, far6 at 1e6).\n"
    "\n"
    "options:\n"
    "  -o SCENE.pov     the scene to write\n"
    "  --seed N         seed of the random placement (default 1); same seed, same file\n"
    "  --size N         detail: sphere segments (room), grid cells per side (far, far6,\n"
    "                   nearlight, sharedvert, scaledclose, smoothnormals, distant),\n"
    "                   triangles (slivers, coplanar, hairball), corridor segments\n"
    "                   (axis), objects (contact), quads (coplanarcolor), nesting depth\n"
    "                   (deepunion), shape detail (random)\n",
    NULL,
};

static const char *const render_help[] = {
    "Ray-traces a .pov scene as POV-Ray does into OUT.exr (half RGB, ZIP, linear) and an\n"
    "sRGB preview OUT.png, optionally against a reference with every differing pixel\n"
    "explained. Builds with binned SAH, or with sweep SAH when optimizing; an optimizer\n"
    "option turns the optimizer on, and the initial tree then renders too (the two\n"
    "images must be identical).\n"
    "\n"
    "options:\n"
    "  -o OUT.exr       the image (also --output); OUT.png next to it is the preview\n"
    "  --width W, --height H  image size (default 320 x 240; the camera sets the aspect)\n"
    "  --threads N      render threads, 1..1024 (default: all cores); the image never\n"
    "                   depends on N\n"
    "  --intersect T    the triangle test: watertight (default) or povray (POV-Ray's own,\n"
    "                   with its precision artefacts)\n"
    "  --bvh FILE       render with the tree in FILE (a .bvh tree file from build -o or\n"
    "                   optimize -o) instead of building one\n"
    "  --reference R    compare with POV-Ray (R = povray: rendered to OUT_povray.exr with\n"
    "                   the reference command) or an image file; writes diff.exr next to\n"
    "                   OUT and exits 1 when the comparison FAILs\n"
    "  --report FILE    timings, ray counts, tree and comparison as JSON\n"
    "  --inspect X,Y    trace pixel (X, Y) again and print the record of its ray\n",
    "  --objective O    what the optimizer aims at: rays (default: the SAH's moves, and the\n"
    "                   tree kept is the checkpoint whose sampled ray cost is lowest), sah\n"
    "                   (the lowest SAH cost) or sah-ep (the SAH mixed with where the\n"
    "                   sampled rays end). Checkpoints: batches 0-4, 6, 8, 16, 32, ... and\n"
    "                   the last. Whatever the objective, the initial and the optimized tree\n"
    "                   are priced on the sample and the cheaper one is traced for the\n"
    "                   output (tree_used in the report)\n"
    "  --sample-stride N  the sampled rays: every Nth pixel in x and y and their shadow\n"
    "                   rays, 1..4096 (default 8)\n"
    "  --render-repeat N  render each tree N times, 1..100, in the order A B B A ...; the\n"
    "                   median times count (default 3 when optimizing, else 1)\n"
    "\n"
    "tree options:\n" TREE_OPTIONS LIBRARY_OPTIONS "\n"
    "optimizer options (any of them turns the optimizer on):\n" OPTIMIZER_OPTIONS
    "  --trace FILE     accepted as for optimize, and ignored\n" PROGRESS_NOTE
    " (the optimizer's next batch,\n"
    "the renderer's next block, POV-Ray) and exits with status 130, writing no image it\n"
    "had not finished.\n",
    NULL,
};

static const char *const batch_help[] = {
    "Every DIR/*.pov (sorted by name, not recursive) runs through the job pipeline, its\n"
    "artifacts in OUT/<scene>/; then the rows are judged against the baseline and the\n"
    "Markdown summary is printed. Exit 0 when the verdict is pass or warn, 1 on fail, 2 on\n"
    "a bad command line. A scene that fails fails its row and the batch goes on.\n"
    "\n"
    "  --baseline FILE        judge against the rows a previous --write-baseline (or --json)\n"
    "                         wrote; a scene in it that did not run fails, a new one warns\n"
    "  --write-baseline FILE  write this run's rows as the next baseline\n"
    "  --json FILE            the rows with their verdicts and reasons, and the summary\n"
    "  --markdown FILE        the summary printed on stdout\n"
    "  --junit FILE           JUnit XML: testsuite bvhopt-batch, one testcase per scene\n"
    "  --out DIR              the artifacts folder (default ./batch-out)\n"
    "  -L DIR                 also search DIR for #include files (repeatable)\n"
    "  --confine              includes only from each scene's own folder (no -L)\n"
    "\n"
    "Thresholds (a row fails or warns when a number is strictly above its threshold):\n"
    "  --threshold-cost-fail PCT   SAH cost (built or optimized) worse than the baseline's\n"
    "                              by more than PCT percent fails (default 1)\n"
    "  --threshold-cost-warn PCT   ... warns (default 0.2)\n"
    "  --threshold-mean-error X    a compared image's mean error above X fails (1e-4)\n"
    "  --threshold-comparison fail|ignore  whether the comparison's FAIL fails (fail)\n"
    "  --threshold-render-warn PCT render_seconds slower by more than PCT percent warns\n"
    "                              (default 25; timing never fails a row)\n"
    "  --threshold-render-min S    ... and by more than S seconds (default 0.05)\n",
    "\n"
    "Job settings (job_spec; batch defaults 320 x 240 and --time-limit 2):\n"
    "  --width W --height H --threads N --builder median|sweep|binned --bins N --ct X --ci Y\n"
    "  --optimize true|false --select combined|area|random --batch F --converge N --seed N\n"
    "  --collapse true|false --max-leaf N --time-limit S --max-batches N --target-cost C\n"
    "  --wall-seconds S --reference povray|none\n"
    "\n"
    "Slurm (the scenes as one job array, a task each, instead of one after another here):\n"
    "  --slurm                 submit one array job (sbatch --wait), wait for it, then judge\n"
    "                          and write exactly what a run here would; each row's ran_on is\n"
    "                          slurm:NODE/JOB_TASK. DIR, OUT and this program must have the\n"
    "                          same paths on the nodes (a shared file system). A task that\n"
    "                          leaves no row (crashed, killed, out of time) fails its scene\n"
    "                          with reason slurm, naming its output in OUT/.slurm/\n"
    "  --sbatch PATH           the sbatch to run (default: sbatch on PATH)\n"
    "  --slurm-partition NAME  the partition (default: the cluster's default one)\n"
    "  --slurm-time MINUTES    each task's time limit (default: the partition's)\n"
    "  Slurm's own settings come from its environment (SLURM_CONF and the like).\n" PROGRESS_NOTE
    " (in-process runs;\n"
    "the scene that runs is canceled) and exits with status 130 without judging or\n"
    "writing the summary and report files.\n",
    NULL,
};

const char job__cli_help_footer[] =
    "\n"
    "Scene files: a POV-Ray 3.7 scene (NAME.pov: its triangles in world space), or OBJ,\n"
    "PLY, glTF and the other formats assimp reads, optionally gzipped (NAME.obj.gz).\n"
    "Exit status: 0 ok, 1 bad input file, 2 bad command line, 3 internal error, 130\n"
    "interrupted (Ctrl-C). Errors are one line on stderr, starting with \"bvhopt: \".\n";

const char *const *job__cli_help_text(const char *name) {
    static const struct {
        const char *name;
        const char *const *text;
    } texts[] = {
        {"check", check_help},   {"build", build_help},     {"optimize", optimize_help},
        {"main", main_help},     {"convert", convert_help}, {"generate", generate_help},
        {"render", render_help}, {"batch", batch_help},
    };
    for (size_t k = 0; k < sizeof texts / sizeof texts[0]; ++k) {
        if (strcmp(texts[k].name, name) == 0) {
            return texts[k].text;
        }
    }
    return NULL;
}
