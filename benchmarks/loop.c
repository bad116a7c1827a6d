/* The tabular Q-learning of aquajax (aquajax/loop.py, aquajax/fastloop.py) in C: one run, one env,
 * double precision, one core. aquajax-bench compiles it and measures the trainer against it.
 *
 *   cc -O3 -march=native -o loop benchmarks/loop.c -lm
 *   ./loop PROBLEM [DUMP]
 *
 * PROBLEM is a text file of records "name count value ..." written by aquajax.bench
 * (aquajax.fastloop.problem: growth coefficients g_*, forcing T/DO/UIA and w_ref per day, feed
 * levels, temperatures, grid, reward, agent and loop settings, and the seed of the draws).
 * It prints one JSON line: episodes trained, steps, seconds of the training loop alone,
 * steps_per_s and a checksum (the sum of the Q table). DUMP, if given, receives the table and
 * the per-episode policy changes in the same record format.
 *
 * The algorithm and its semantics are those of aquajax.fastloop.run: reward timing current /
 * next / previous, episodes of the culture period ("fixed") or ending in the last time and weight
 * bin ("last_bins"), the greedy-table stopping rule (stop_patience consecutive episodes without
 * a change of any state's greedy action; 0: never) kept incrementally, and one uniform draw per
 * decision from splitmix64: draw n of the stream has the state seed + (n + 1) * 0x9E3779B97F4A7C15
 * and is the top 53 bits of its output times 2^-53; episode e takes draws e * max_steps ...
 * As in fastloop, the Euler step's constants are precomputed per (forcing day, action); unlike
 * it, a step takes w^m and w^n as exp(m log w) and exp(n log w) (one log for both; the results
 * agree with fastloop's pow to about 1e-15, not bit for bit). */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under a strict -std= */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAX_RECORDS 128

typedef struct {
  char name[48];
  long n;
  double *v;
} record;

static record records[MAX_RECORDS];
static int n_records;

static void die(const char *what, const char *detail) {
  fprintf(stderr, "loop: %s%s\n", what, detail);
  exit(2);
}

static void read_problem(const char *path) {
  FILE *file = fopen(path, "r");
  if (!file) die("cannot open ", path);
  char name[48];
  long n;
  while (fscanf(file, "%47s %ld", name, &n) == 2) {
    if (n_records == MAX_RECORDS) die("too many records in ", path);
    if (n < 0) die("negative count for ", name);
    record *r = &records[n_records++];
    strcpy(r->name, name);
    r->n = n;
    r->v = malloc((size_t)(n ? n : 1) * sizeof(double));
    for (long i = 0; i < n; i++)
      if (fscanf(file, "%lf", &r->v[i]) != 1) die("bad value in record ", name);
  }
  if (!feof(file)) die("malformed problem file ", path);
  fclose(file);
}

static const record *find(const char *name) {
  for (int i = 0; i < n_records; i++)
    if (strcmp(records[i].name, name) == 0) return &records[i];
  die("missing record ", name);
  return NULL;
}

static double num(const char *name) {
  const record *r = find(name);
  if (r->n != 1) die("expected one value for ", name);
  return r->v[0];
}

static const double *arr(const char *name, long *n) {
  const record *r = find(name);
  if (r->n < 1) die("empty record ", name);
  *n = r->n;
  return r->v;
}

static inline double at(const double *x, long n, long t) { return x[t < n ? t : n - 1]; }

static inline uint64_t splitmix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

int main(int argc, char **argv) {
  if (argc < 2 || argc > 3) {
    fprintf(stderr, "usage: %s PROBLEM [DUMP]\n", argv[0]);
    return 2;
  }
  read_problem(argv[1]);

  /* Growth coefficients (aquajax.growth.GrowthParams). */
  const double m = num("g_m"), n = num("g_n"), b = num("g_b"), a = num("g_a"), h = num("g_h"),
               rho = num("g_rho"), kmin = num("g_kmin"), j = num("g_j"), Topt = num("g_Topt"),
               Tmin = num("g_Tmin"), Tmax = num("g_Tmax"), kappa = num("g_kappa"),
               DOcrit = num("g_DOcrit"), DOmin = num("g_DOmin"), UIAcrit = num("g_UIAcrit"),
               UIAmax = num("g_UIAmax"), wf = num("g_w_floor");
  const int do_uia = num("g_apply_do_uia") > 0, swap = num("g_swap_tau_denominators") > 0;
  long nT, nDO, nUIA, nref, nfeed, ntemps, nc;
  const double *Tf = arr("T", &nT), *DOf = arr("DO", &nDO), *UIAf = arr("UIA", &nUIA);
  const double *w_ref = arr("w_ref", &nref), *feeds = arr("feeds", &nfeed), *temps = arr("temps", &ntemps);
  const double *c = arr("c", &nc);
  if (nc != 4) die("expected 4 reward weights", "");
  const int tank = num("tank") > 0, n_temp = (int)num("n_temp");
  const int NA = (int)nfeed * n_temp, nw = (int)num("n_wbins"), nt = (int)num("n_tbins"), NS = nw * nt;
  const int dt = (int)num("dt"), timing = (int)num("timing"), last_bins = num("last_bins") > 0;
  const int max_steps = (int)num("max_steps"), H = (int)num("horizon"), substeps = (int)num("substeps");
  const double dw = num("dw"), w_min = num("w_min"), w0 = num("w0"), lam = num("lam");
  const double days = num("step_days") / substeps, alpha = num("alpha"), gamma = num("gamma");
  const double eps0 = num("eps0"), t_eps = num("t_eps"), q_init = num("q_init"), q_max = num("q_init_max_feed");
  const long patience = (long)num("stop_patience"), episodes = (long)num("episodes");
  const uint64_t seed = (uint64_t)num("seed"), G = 0x9E3779B97F4A7C15ull;
  if (ntemps < n_temp || NA < 1 || nw < 1 || nt < 1 || dt < 1 || max_steps < 1 || substeps < 1)
    die("inconsistent problem sizes", "");

  /* Per (forcing day, action): Psi * v and k of the Euler step; per action: the feed penalty;
   * per step: the forcing day's table offset, the reference weight of the error, the time bin. */
  const long n_days = nT > nDO ? (nT > nUIA ? nT : nUIA) : (nDO > nUIA ? nDO : nUIA);
  double *pv = malloc(sizeof(double) * n_days * NA), *kk = malloc(sizeof(double) * n_days * NA);
  for (long d = 0; d < n_days; d++) {
    const double DO = at(DOf, nDO, d), UIA = at(UIAf, nUIA, d);
    double sig = 1.0, vv = 1.0;
    if (do_uia) {
      if (DO <= DOmin) sig = 0.0;
      else if (DO <= DOcrit) sig = (DO - DOmin) / (DOcrit - DOmin);
      if (UIA >= UIAmax) vv = 0.0;
      else if (UIA >= UIAcrit) vv = (UIAmax - UIA) / (UIAmax - UIAcrit);
    }
    for (int act = 0; act < NA; act++) {
      const double f = feeds[act / n_temp], T = tank ? temps[act % n_temp] : at(Tf, nT, d);
      double x;
      if (T > Topt) x = (T - Topt) / (swap ? Topt - Tmin : Tmax - Topt);
      else x = (Topt - T) / (swap ? Tmax - Topt : Topt - Tmin);
      const double tau = exp(-kappa * pow(x, 4.0));
      pv[d * NA + act] = h * rho * f * b * (1 - a) * tau * sig * vv;
      kk[d * NA + act] = kmin * exp(j * (T - Tmin));
    }
  }
  double *fpen = malloc(sizeof(double) * NA), *refs = malloc(sizeof(double) * max_steps);
  int *gday = malloc(sizeof(int) * max_steps), *toff = malloc(sizeof(int) * (max_steps + 1));
  for (int act = 0; act < NA; act++) {
    const double f = feeds[act / n_temp];
    fpen[act] = lam * (c[2] * f * f + c[3] * fabs(f));
  }
  for (int t = 0; t < max_steps; t++) {
    const long day = timing == 1 ? t + 1 : timing == 2 ? (t > 0 ? t - 1 : 0) : t;
    refs[t] = at(w_ref, nref, day);
    gday[t] = (int)((t < n_days ? t : n_days - 1) * NA);
  }
  for (int t = 0; t <= max_steps; t++) toff[t] = (t / dt < nt - 1 ? t / dt : nt - 1) * nw;
  const int after = timing == 1, term_state = last_bins ? NS - 1 : -1, term_t = last_bins ? -1 : H;
  const double nw1 = nw - 1;

  double *q = malloc(sizeof(double) * NS * NA);
  int *greedy = malloc(sizeof(int) * NS), *start = malloc(sizeof(int) * NS);
  long *mark = malloc(sizeof(long) * NS);
  int *changes = malloc(sizeof(int) * (episodes > 0 ? episodes : 1));
  int g0 = 0;
  for (int act = 0; act < NA; act++) {
    const double v = q_init + q_max * (act / n_temp == (int)nfeed - 1);
    for (int s = 0; s < NS; s++) q[s * NA + act] = v;
    if (v > q[g0]) g0 = act;
  }
  for (int s = 0; s < NS; s++) greedy[s] = g0, start[s] = 0, mark[s] = -1;
  const double x0 = (w0 - w_min) / dw;
  const int s0 = toff[0] + (x0 < 1.0 ? 0 : x0 >= nw1 ? nw - 1 : (int)x0);

  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  long ep = 0, steps = 0, unchanged = 0;
  while (ep < episodes) {
    const double p = 1.0 - eps0 * exp(-(double)ep / t_eps), om = 1.0 - p;
    uint64_t state = seed + (uint64_t)ep * (uint64_t)max_steps * G;
    int diff = 0, s = s0, t = 0;
    double w = w0;
    while (t < max_steps) {
      state += G;
      const double u = (double)(splitmix64(state) >> 11) * 0x1.0p-53;
      int act;
      if (u < p) {
        act = greedy[s];
      } else {
        act = (int)((u - p) / om * NA);
        if (act > NA - 1) act = NA - 1;
      }
      const double k_psi = pv[gday[t] + act], k_cat = kk[gday[t] + act];
      double w2 = w;
      for (int i = 0; i < substeps; i++) { /* w^m and w^n as exp(m log w), exp(n log w): one log for both */
        const double lw = log(w2 > wf ? w2 : wf);
        w2 = w2 + days * (k_psi * exp(m * lw) - k_cat * exp(n * lw));
        if (w2 < wf) w2 = wf;
      }
      const int t2 = t + 1;
      const double x = (w2 - w_min) / dw;
      const int s2 = toff[t2] + (x < 1.0 ? 0 : x >= nw1 ? nw - 1 : (int)x);
      const double ref = refs[t], err = ((after ? w2 : w) - ref) / ref;
      const double r = -(c[0] * err * err + c[1] * fabs(err)) - fpen[act];
      double *row = q + (long)s * NA;
      const double old = row[act];
      const int terminal = s2 == term_state || t2 == term_t;
      const double target = terminal ? r : r + gamma * q[(long)s2 * NA + greedy[s2]];
      const double new = old + alpha * (target - old);
      row[act] = new;
      /* The row's greedy action (its first maximum) after the update. */
      const int g = greedy[s];
      int ng = g;
      if (act == g) {
        if (new < old) {
          double best = row[0];
          ng = 0;
          for (int i = 1; i < NA; i++)
            if (row[i] > best) best = row[i], ng = i;
        }
      } else if (new > row[g] || (new == row[g] && act < g)) {
        ng = act;
      }
      if (ng != g) {
        greedy[s] = ng;
        if (mark[s] != ep) { /* first change of this state in the episode: g was its start action */
          mark[s] = ep, start[s] = g;
          diff += 1;
        } else {
          diff += (ng != start[s]) - (g != start[s]);
        }
      }
      w = w2, s = s2, t = t2;
      if (terminal) break;
    }
    steps += t;
    changes[ep++] = diff;
    unchanged = diff == 0 ? unchanged + 1 : 0;
    if (patience > 0 && unchanged >= patience) break;
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  const double seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);

  double checksum = 0.0;
  for (long i = 0; i < (long)NS * NA; i++) checksum += q[i];
  printf("{\"episodes\": %ld, \"steps\": %ld, \"seconds\": %.6f, \"steps_per_s\": %.1f, \"checksum\": %.17g}\n",
         ep, steps, seconds, seconds > 0 ? steps / seconds : 0.0, checksum);
  if (argc == 3) {
    FILE *out = fopen(argv[2], "w");
    if (!out) die("cannot write ", argv[2]);
    fprintf(out, "q %ld", (long)NS * NA);
    for (long i = 0; i < (long)NS * NA; i++) fprintf(out, " %.17g", q[i]);
    fprintf(out, "\nchanges %ld", ep);
    for (long i = 0; i < ep; i++) fprintf(out, " %d", changes[i]);
    fprintf(out, "\n");
    fclose(out);
  }
  return 0;
}
