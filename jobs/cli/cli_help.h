/* The per-command help of bvhopt: what `bvhopt COMMAND --help` and `bvhopt help COMMAND`
 * print after the usage line (cli.c). Private to the jobs module. */
#ifndef JOBS_CLI_HELP_H
#define JOBS_CLI_HELP_H

/* The help text of command `name`: its description and every option it takes, in parts
 * (C11 compilers need only take string literals of up to 4095 characters), ending with
 * NULL. NULL for a command without one (help, version). */
const char *const *job__cli_help_text(const char *name);

/* What every command's help ends with: scene file formats and exit statuses. */
extern const char job__cli_help_footer[];

#endif
