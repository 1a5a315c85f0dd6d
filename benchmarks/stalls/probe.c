/* probe: an independent wake-up lateness probe (issue 10).
 * Every period (absolute CLOCK_MONOTONIC deadlines, clock_nanosleep TIMER_ABSTIME) it records:
 * deadline, wake (MONOTONIC), wake (REALTIME), the steal time of CPU 0 and CPU 1 (/proc/stat,
 * 10 ms units -> ns), the watched thread's run time and run delay (/proc/PID/schedstat, ns),
 * and its own run delay. Binary records, written at the end or on SIGTERM/SIGINT (nothing
 * allocated or written while it runs).  usage: probe CPU PRIO(0=OTHER) SECONDS OUTFILE [WATCH_PID] [PERIOD_US]  */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

typedef struct { int64_t deadline, wake, real, steal0, steal1, wrun, wdelay, odelay; } rec_t;

static int64_t ns(clockid_t c) { struct timespec t; clock_gettime(c, &t); return t.tv_sec * 1000000000LL + t.tv_nsec; }

static volatile sig_atomic_t stop;
static void on_term(int sig) { (void)sig; stop = 1; }  /* SIGTERM/SIGINT: write what was recorded */

static char buf[8192];
static void steal(int fd, int64_t *s0, int64_t *s1) {
  ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
  if (n <= 0) { *s0 = *s1 = -1; return; }
  buf[n] = 0;
  char *p = buf;
  *s0 = *s1 = -1;
  while ((p = strstr(p, "\ncpu")) != NULL) {
    p += 4;
    int cpu; unsigned long long v[8];
    if (sscanf(p, "%d %llu %llu %llu %llu %llu %llu %llu %llu", &cpu, &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]) == 9) {
      int64_t s = (int64_t)v[7] * 10000000LL; /* USER_HZ = 100 */
      if (cpu == 0) *s0 = s; else if (cpu == 1) *s1 = s;
    }
  }
}
static void sstat(int fd, int64_t *run, int64_t *delay) {
  char b[128]; *run = *delay = -1;
  if (fd < 0) return;
  ssize_t n = pread(fd, b, sizeof b - 1, 0);
  if (n <= 0) return;
  b[n] = 0;
  long long r, d; if (sscanf(b, "%lld %lld", &r, &d) == 2) { *run = r; *delay = d; }
}

int main(int argc, char **argv) {
  if (argc < 5) { fprintf(stderr, "usage: probe CPU PRIO SECONDS OUT [WATCH_PID] [PERIOD_US]\n"); return 2; }
  int cpu = atoi(argv[1]), prio = atoi(argv[2]);
  double secs = atof(argv[3]);
  int watch = argc > 5 ? atoi(argv[5]) : 0;
  int64_t period = (argc > 6 ? atoll(argv[6]) : 1000) * 1000LL;
  size_t n = (size_t)(secs * 1e9 / period) + 2;
  rec_t *r = calloc(n, sizeof *r);
  if (!r) return 1;
  cpu_set_t set; CPU_ZERO(&set); CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set)) perror("affinity");
  if (prio > 0) { struct sched_param sp = { .sched_priority = prio }; if (sched_setscheduler(0, SCHED_FIFO, &sp)) perror("fifo"); }
  prctl(PR_SET_TIMERSLACK, 1, 0, 0, 0);
  memset(r, 0, n * sizeof *r);
  if (mlockall(MCL_CURRENT | MCL_FUTURE)) perror("mlockall");
  int fs = open("/proc/stat", O_RDONLY), fo = open("/proc/thread-self/schedstat", O_RDONLY), fw = -1;
  char path[64];
  if (watch) { snprintf(path, sizeof path, "/proc/%d/schedstat", watch); fw = open(path, O_RDONLY); }
  struct sigaction sa; memset(&sa, 0, sizeof sa); sa.sa_handler = on_term;
  sigaction(SIGTERM, &sa, NULL); sigaction(SIGINT, &sa, NULL);
  struct timespec ts;
  int64_t d = ns(CLOCK_MONOTONIC) + period;
  size_t i = 0;
  for (; i < n - 1; i++) {
    ts.tv_sec = d / 1000000000LL; ts.tv_nsec = d % 1000000000LL;
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR && !stop) {}
    if (stop) break;
    rec_t *x = &r[i];
    x->deadline = d; x->wake = ns(CLOCK_MONOTONIC); x->real = ns(CLOCK_REALTIME);
    steal(fs, &x->steal0, &x->steal1);
    int64_t dummy; sstat(fw, &x->wrun, &x->wdelay); sstat(fo, &dummy, &x->odelay);
    if (watch && x->wrun < 0 && i > 10) { i++; break; }  /* the watched process ended */
    d += period;
    int64_t now = ns(CLOCK_MONOTONIC);
    while (d < now) d += period;  /* keep the grid */
  }
  FILE *f = fopen(argv[4], "wb");
  if (!f) { perror("out"); return 1; }
  fwrite(r, sizeof *r, i, f);
  fclose(f);
  return 0;
}
