/* Replay a recording through @P@_step on a host: reads records of @M@_NY + 1 native floats
 * (the channels, then the speed in m/s) from standard input and writes, per record,
 * @M@_NU road heights (m), @M@_NU tyre loads (N) as native floats and the status as a
 * native uint32. Exit status 0, or 2 on a short record. */
#include <stdint.h>
#include <stdio.h>
#include "@P@.h"

static @P@_state state;

int main(void)
{
    float in[@M@_NY + 1];
    float road[@M@_NU];
    float loads[@M@_NU];
    size_t got;
    @P@_init(&state);
    while ((got = fread(in, sizeof in[0], @M@_NY + 1, stdin)) == (size_t)(@M@_NY + 1)) {
        uint32_t status = @P@_step(&state, in, in[@M@_NY], road, loads);
        (void)fwrite(road, sizeof road[0], @M@_NU, stdout);
        (void)fwrite(loads, sizeof loads[0], @M@_NU, stdout);
        (void)fwrite(&status, sizeof status, 1, stdout);
    }
    return (got == 0U) ? 0 : 2;
}
