/* The machine's own timing floor for scripts/bench_haptic_loop.py --host-floor.
 *
 * A bare C loop, SCHED_FIFO and mlockall, that sleeps to absolute 1/rate deadlines with
 * clock_nanosleep(TIMER_ABSTIME) and does nothing else: any period far above 1/rate is a stall
 * of the kernel or of the hypervisor, not of Python or of the haptic loop.
 *
 *   rt_pacer SECONDS RATE_HZ PRIORITY GAP_MS [CPU]
 *
 * CPU pins it to that CPU (a stall of one virtual CPU shows only on that CPU).
 * Prints "gap END_UNIX_S PERIOD_MS" for every period above GAP_MS (END: CLOCK_REALTIME at the
 * wake-up that ended it), then "summary N P50_MS P99_MS P999_MS MAX_MS REALTIME LOCKED".
 */
#define _GNU_SOURCE
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <time.h>

static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double ms_between(struct timespec a, struct timespec b) {
  return (b.tv_sec - a.tv_sec) * 1e3 + (b.tv_nsec - a.tv_nsec) / 1e6;
}

int main(int argc, char **argv) {
  if (argc != 5 && argc != 6) {
    fprintf(stderr, "usage: %s SECONDS RATE_HZ PRIORITY GAP_MS [CPU]\n", argv[0]);
    return 2;
  }
  double seconds = atof(argv[1]), rate = atof(argv[2]), gap_ms = atof(argv[4]);
  long n = (long)(seconds * rate), period_ns = (long)(1e9 / rate);
  if (n < 2 || period_ns <= 0) {
    fprintf(stderr, "bad SECONDS or RATE_HZ\n");
    return 2;
  }
  if (argc == 6) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(atoi(argv[5]), &set);
    if (sched_setaffinity(0, sizeof(set), &set) != 0) perror("sched_setaffinity");
  }
  struct sched_param sp = {.sched_priority = atoi(argv[3])};
  int realtime = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
  int locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  double *periods = malloc(sizeof(double) * n);
  if (!periods) return 1;
  struct timespec next, now, prev, wall;
  clock_gettime(CLOCK_MONOTONIC, &next);
  prev = next;
  for (long i = 0; i < n; i++) {
    next.tv_nsec += period_ns;
    while (next.tv_nsec >= 1000000000L) {
      next.tv_nsec -= 1000000000L;
      next.tv_sec++;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
    clock_gettime(CLOCK_MONOTONIC, &now);
    periods[i] = ms_between(prev, now);
    prev = now;
    if (periods[i] > gap_ms) {
      clock_gettime(CLOCK_REALTIME, &wall);
      printf("gap %.6f %.3f\n", wall.tv_sec + wall.tv_nsec / 1e9, periods[i]);
    }
    if (ms_between(next, now) > 1e3 / rate) next = now; /* late: new grid, no burst */
  }
  qsort(periods, n, sizeof(double), cmp);
  printf("summary %ld %.4f %.4f %.4f %.4f %d %d\n", n, periods[n / 2], periods[(long)(0.99 * n)],
         periods[(long)(0.999 * n)], periods[n - 1], realtime, locked);
  free(periods);
  return 0;
}
