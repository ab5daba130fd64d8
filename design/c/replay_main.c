/* Replay a recorded run through the C runtime: reads "error reference frequency_hz" lines
 * (C99 hex floats or nan) from stdin, writes one command per line (hex float) to stdout and
 * the watchdog count to stderr. Build with the exported header as controller.h:
 *   gcc -std=c99 -Wall -Wextra -Werror -O2 -I. -I<dir of controller.h> replay_main.c
 *       activeseat_runtime.c -lm */
#include <stdio.h>
#include <stdlib.h>

#include "activeseat_runtime.h"
#include "controller.h"

static double state[AS_STATE_LEN];
static double work[8 * AS_PARAMS_LEN];

int main(void)
{
    char line[256];
    if (as_work_length(AS_PARAMS) > sizeof work / sizeof work[0]) {
        return 3;
    }
    as_reset(state, AS_STATE_INIT, AS_STATE_LEN);
    while (fgets(line, sizeof line, stdin)) {
        char *end;
        double e = strtod(line, &end);
        double r = strtod(end, &end);
        double f = strtod(end, &end);
        printf("%a\n", as_step(state, AS_PARAMS, e, r, f, work));
    }
    fprintf(stderr, "%.0f\n", as_watchdog_events(state));
    return 0;
}
