/* Times btr_replay_step through the C ABI on demonstrations unlike each other: the
 * same sets as `btr-dev bench --scenario unlike` (every sensor a random walk over
 * [-1, 1], the run following the first demonstration with noise), generated here
 * with the same generator, so the two measure the same thing.
 *
 *   bench_unlike DEMOS SAMPLES SENSORS THREADS [STEPS]
 *
 * Prints the median step over the whole run, over its last quarter, and the 99th
 * percentile, in milliseconds. */
#define _POSIX_C_SOURCE 199309L
#include <btr.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* xorshift64*, as btr's synthetic::Rng */
static uint64_t rng_state;
static void rng_seed(uint64_t seed) { rng_state = (seed * 0x9e3779b97f4a7c15ULL) | 1; }
static double uniform(void) {
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return (double)((rng_state * 0x2545f4914f6cdd1dULL) >> 11) / (double)(1ULL << 53);
}

static int check(btr_status status, const char *what) {
  if (status != BTR_OK && status != BTR_FINISHED) {
    fprintf(stderr, "%s: %s: %s\n", what, btr_status_string(status), btr_last_error());
    return 1;
  }
  return 0;
}

static int by_value(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double percentile(double *sorted, size_t n, double q) {
  return sorted[(size_t)((double)(n - 1) * q + 0.5)];
}

int main(int argc, char **argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: %s DEMOS SAMPLES SENSORS THREADS [STEPS]\n", argv[0]);
    return 2;
  }
  size_t demos = strtoul(argv[1], NULL, 10), samples = strtoul(argv[2], NULL, 10);
  size_t sensors = strtoul(argv[3], NULL, 10), threads = strtoul(argv[4], NULL, 10);
  size_t steps = argc > 5 ? strtoul(argv[5], NULL, 10) : samples;
  if (demos < 1 || samples < 2 || sensors < 1 || steps < 1) {
    fprintf(stderr, "need DEMOS >= 1, SAMPLES >= 2, SENSORS >= 1, STEPS >= 1\n");
    return 2;
  }
  size_t channel_count = sensors + 2;
  btr_channel *channels = calloc(channel_count, sizeof *channels);
  char(*names)[24] = calloc(channel_count, sizeof *names);
  for (size_t k = 0; k < channel_count; k++) {
    int motor = k >= sensors;
    if (motor) {
      snprintf(names[k], sizeof names[k], "%s", k == sensors ? "left" : "right");
    } else {
      snprintf(names[k], sizeof names[k], "s%zu", k);
    }
    channels[k].name = names[k];
    channels[k].kind = motor ? BTR_CHANNEL_MOTOR : BTR_CHANNEL_SENSOR;
    channels[k].min = -1.0;
    channels[k].max = 1.0;
    channels[k].sigma = motor ? 0.0 : 0.1;
    channels[k].weight = 1.0;
  }
  btr_model *model = NULL;
  if (check(btr_model_new(channels, channel_count, &model), "btr_model_new")) return 1;
  if (check(btr_model_set_param(model, "threads", (double)threads), "threads")) return 1;
  /* demonstrations: as synthetic::unlike_model(seed 7) */
  double *s = malloc(samples * sensors * sizeof *s), *m = malloc(samples * 2 * sizeof *m);
  double *first = malloc(samples * sensors * sizeof *first), *row = malloc(sensors * sizeof *row);
  rng_seed(7 ^ 0x0dd5);
  for (size_t i = 0; i < demos; i++) {
    for (size_t k = 0; k < sensors; k++) row[k] = 2.0 * uniform() - 1.0;
    for (size_t t = 0; t < samples; t++) {
      memcpy(&s[t * sensors], row, sensors * sizeof *row);
      m[2 * t] = 0.5 + 0.4 * row[0];
      m[2 * t + 1] = 0.5 - 0.4 * row[sensors - 1];
      for (size_t k = 0; k < sensors; k++) {
        double next = row[k] + 0.16 * (uniform() - 0.5);
        row[k] = next > 1.0 ? 2.0 - next : next < -1.0 ? -2.0 - next : next;
      }
    }
    if (i == 0) memcpy(first, s, samples * sensors * sizeof *s);
    if (check(btr_model_add_demo(model, s, m, samples), "btr_model_add_demo")) return 1;
  }
  btr_replay *replay = NULL;
  if (check(btr_replay_new(model, &replay), "btr_replay_new")) return 1;
  /* the run: synthetic::following_observations(seed 11) */
  double *obs = malloc(steps * sensors * sizeof *obs);
  rng_seed(11 ^ 0xf011);
  for (size_t t = 0; t < steps; t++) {
    size_t at = t < samples ? t : samples - 1;
    for (size_t k = 0; k < sensors; k++) {
      double z = first[at * sensors + k] + 0.05 * (uniform() - 0.5);
      obs[t * sensors + k] = z < -1.0 ? -1.0 : z > 1.0 ? 1.0 : z;
    }
  }
  double command[2], *ms = malloc(steps * sizeof *ms);
  if (check(btr_replay_step(replay, obs, sensors, command, 2), "warm-up step")) return 1;
  if (check(btr_replay_reset(replay), "btr_replay_reset")) return 1;
  for (size_t t = 0; t < steps; t++) {
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    btr_status status = btr_replay_step(replay, &obs[t * sensors], sensors, command, 2);
    clock_gettime(CLOCK_MONOTONIC, &b);
    if (check(status, "btr_replay_step")) return 1;
    ms[t] = (double)(b.tv_sec - a.tv_sec) * 1e3 + (double)(b.tv_nsec - a.tv_nsec) * 1e-6;
  }
  size_t tail_n = (steps + 3) / 4;
  double *tail = malloc(tail_n * sizeof *tail);
  memcpy(tail, &ms[steps - tail_n], tail_n * sizeof *tail);
  qsort(tail, tail_n, sizeof *tail, by_value);
  qsort(ms, steps, sizeof *ms, by_value);
  printf("unlike %zux%zux%zu threads %zu steps %zu: median %.3f ms, tail median %.3f ms, p99 %.3f ms\n",
         demos, samples, sensors, threads, steps, percentile(ms, steps, 0.5),
         percentile(tail, tail_n, 0.5), percentile(ms, steps, 0.99));
  btr_replay_free(replay);
  btr_model_free(model);
  free(channels);
  free(names);
  free(s);
  free(m);
  free(first);
  free(row);
  free(obs);
  free(ms);
  free(tail);
  return 0;
}
