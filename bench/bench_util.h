/*
 * bench_util.h: what the benchmarks of cogmesh-bench share: their clocks
 * (wall and process CPU seconds), the process's peak memory, and one
 * random number generator (splitmix64), so that every bench times and
 * samples alike.
 */
#ifndef COG_BENCH_UTIL_H
#define COG_BENCH_UTIL_H

#include <stdint.h>
#include <sys/resource.h>
#include <time.h>

/* Monotonic wall-clock seconds. */
static inline double bench_wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* CPU seconds of the process (all its threads). */
static inline double bench_cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Peak resident memory of the process so far, in bytes. */
static inline double bench_peak_bytes(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_maxrss * 1024.0;
}

/* splitmix64: the next 64 random bits of the sequence of state *s. */
static inline uint64_t bench_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* A uniform double in [0, 1) from the sequence of state *s. */
static inline double bench_uniform(uint64_t *s)
{
    return (double)(bench_next(s) >> 11) * (1.0 / 9007199254740992.0);
}

#endif
