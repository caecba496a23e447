/* C tests of the tuner (SPEC §14): btr_model_score, btr_model_tune, btr_model_sensor_sigma.
 * A demo set whose best σ is known (runs along one path that differ only by sensor noise
 * of a known sd) is tuned from a σ 4 times too large; the result is checked against the
 * noise, against the score, against a second run on another thread count, and a failed
 * call is checked to change nothing.
 * Usage: test_tune   Prints "N passed, M failed" and exits non-zero on any failure. */
#include <btr.h>

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "btr_check.h"

/* SplitMix64 and Box–Muller: the noise of the demonstrations, the same on every machine. */
static uint64_t state = 12345;
static double uniform(void) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return ((double)(z >> 11) + 0.5) / 9007199254740992.0;
}
static double gauss(void) { return sqrt(-2.0 * log(uniform())) * cos(6.283185307179586 * uniform()); }

enum { DEMOS = 6, SAMPLES = 60 };

/* Two sensors of one group ("ab") and one motor; DEMOS runs along one path with sensor
 * noise of sd `noise`; both σ start at `sigma`. */
static btr_model *noisy_runs(double noise, double sigma) {
  char json[512];
  snprintf(json, sizeof json,
           "{\"channels\": ["
           "{\"name\": \"a\", \"kind\": \"sensor\", \"min\": -1.5, \"max\": 1.5, \"sigma\": %.17g, \"group\": \"ab\"},"
           "{\"name\": \"b\", \"kind\": \"sensor\", \"min\": -1.5, \"max\": 1.5, \"sigma\": %.17g, \"group\": \"ab\"},"
           "{\"name\": \"speed\", \"kind\": \"motor\", \"min\": -1, \"max\": 1}], \"demos\": []}",
           sigma, sigma);
  btr_model *model = NULL;
  CHECK_STATUS(btr_model_from_json(json, strlen(json), &model), BTR_OK);
  if (model == NULL) {
    exit(1);
  }
  state = 12345;
  double sensors[SAMPLES * 2];
  double motors[SAMPLES];
  for (int d = 0; d < DEMOS; ++d) {
    for (int t = 0; t < SAMPLES; ++t) {
      double s = (double)t / SAMPLES * 6.283185307179586;
      sensors[2 * t] = sin(s) + noise * gauss();
      sensors[2 * t + 1] = cos(2.0 * s) + noise * gauss();
      motors[t] = sin(1.5 * s);
    }
    CHECK_STATUS(btr_model_add_demo(model, sensors, motors, SAMPLES), BTR_OK);
  }
  return model;
}

static void params_of(const btr_model *model, double out[5]) {
  CHECK_STATUS(btr_model_get_param(model, "theta_tau", &out[0]), BTR_OK);
  CHECK_STATUS(btr_model_get_param(model, "theta_i", &out[1]), BTR_OK);
  CHECK_STATUS(btr_model_get_param(model, "alpha", &out[2]), BTR_OK);
  CHECK_STATUS(btr_model_sensor_sigma(model, 0, &out[3]), BTR_OK);
  CHECK_STATUS(btr_model_sensor_sigma(model, 1, &out[4]), BTR_OK);
}

int main(void) {
  const double noise = 0.2;
  btr_model *model = noisy_runs(noise, 4.0 * noise);
  btr_model *copy = noisy_runs(noise, 4.0 * noise);

  /* the score of the start is what the tuner reports as its start */
  btr_score start;
  CHECK_STATUS(btr_model_score(model, 1, &start), BTR_OK);
  CHECK(start.folds == DEMOS);
  CHECK(start.value > 0.0 && start.value < 1.0);
  btr_score again;
  CHECK_STATUS(btr_model_score(model, 2, &again), BTR_OK);
  CHECK(again.value == start.value && again.surprise == start.surprise);

  /* a failed call changes nothing */
  double before[5], after[5];
  params_of(model, before);
  btr_tune_options options;
  CHECK_STATUS(btr_tune_options_default(&options), BTR_OK);
  options.only = "sigma.ba";
  btr_tune_result result;
  result.evaluations = -1.0;
  CHECK_STATUS(btr_model_tune(model, &options, &result), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(strstr(btr_last_error(), "sigma.ab") != NULL);
  CHECK(result.evaluations == -1.0); /* not written */
  params_of(model, after);
  CHECK(memcmp(before, after, sizeof before) == 0);

  /* σ only, from 4 times too large: between the noise and 2.5 times it (a replayed
   * reading and the recorded one each carry the noise), one σ for the group */
  options.only = "sigma";
  options.max_evaluations = 40;
  options.threads = 1;
  CHECK_STATUS(btr_model_tune(model, &options, &result), BTR_OK);
  params_of(model, after);
  CHECK(after[3] == after[4]);
  CHECK(after[3] >= noise && after[3] <= 2.5 * noise);
  CHECK(after[0] == before[0] && after[1] == before[1] && after[2] == before[2]);
  CHECK(result.start.value == start.value);
  CHECK(result.chosen.value < result.start.value);
  CHECK(result.evaluations <= 40.0 + 1e-9);
  CHECK(result.points >= 2);
  CHECK(result.stop == BTR_TUNE_CONVERGED || result.stop == BTR_TUNE_EVALUATIONS);
  btr_score chosen;
  CHECK_STATUS(btr_model_score(model, 0, &chosen), BTR_OK);
  CHECK(chosen.value == result.chosen.value);

  /* the same seed on two threads: the same parameters */
  options.threads = 2;
  btr_tune_result other;
  CHECK_STATUS(btr_model_tune(copy, &options, &other), BTR_OK);
  double other_params[5];
  params_of(copy, other_params);
  CHECK(memcmp(after, other_params, sizeof after) == 0);
  CHECK(other.chosen.value == result.chosen.value && other.points == result.points);

  /* a replay of the tuned model runs with the chosen σ */
  btr_replay *replay = NULL;
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_OK);
  double obs[2] = {0.0, 1.0}, command[1];
  btr_status s = btr_replay_step(replay, obs, 2, command, 1);
  CHECK(s == BTR_OK || s == BTR_FINISHED);
  CHECK(command[0] >= -1.0 && command[0] <= 1.0);

  btr_replay_free(replay);
  btr_model_free(copy);
  btr_model_free(model);
  printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
