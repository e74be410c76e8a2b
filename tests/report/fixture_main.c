/* report_fixture OUT.h5 [--omit DATASET] [--material M --delta D] [--cycles C] [--runout]
 *                       [--s-upper S] [--lattice NX,NY,NZ]: write a results.h5 fixture (fixture.h) for CLI tests. */
#include "fixture.h"
#include "uhpc/core.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: report_fixture OUT.h5 [options]\n");
        return 2;
    }
    fx_opts o;
    fx_defaults(&o);
    for (int i = 2; i < argc; i++) {
        if (!strcmp(argv[i], "--omit") && i + 1 < argc)
            o.omit = argv[++i];
        else if (!strcmp(argv[i], "--material") && i + 1 < argc)
            o.material = argv[++i];
        else if (!strcmp(argv[i], "--delta") && i + 1 < argc)
            o.delta = atof(argv[++i]);
        else if (!strcmp(argv[i], "--cycles") && i + 1 < argc)
            o.cycles = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--s-upper") && i + 1 < argc)
            o.s_upper = atof(argv[++i]);
        else if (!strcmp(argv[i], "--lattice") && i + 1 < argc &&
                 sscanf(argv[i + 1], "%d,%d,%d", &o.nx, &o.ny, &o.nz) == 3)
            i++;
        else if (!strcmp(argv[i], "--runout"))
            o.failed = 0;
        else {
            fprintf(stderr, "report_fixture: bad argument %s\n", argv[i]);
            return 2;
        }
    }
    if (fx_write_results(argv[1], &o)) {
        fprintf(stderr, "report_fixture: %s\n", uhpc_error_message());
        return 1;
    }
    return 0;
}
