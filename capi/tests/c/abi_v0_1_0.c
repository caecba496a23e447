/* ABI guard: a program written and compiled against the header of release 0.1.0
 * (abi/v0.1.0/btr.h, kept unchanged), run against the library built now. It uses the
 * main calls of that release and checks their results: versions, status texts, a
 * model built from btr_channel structs and row-major arrays, parameters by name,
 * stepping, the queries, errors, and the golden cases replayed to SPEC §12 tolerance.
 * Usage: abi_v0_1_0 CASES.txt   (written by capi/tests/c/golden_to_text.py)
 * Prints "N passed, M failed" and exits non-zero on any failure. */
#include <btr.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if BTR_VERSION_MAJOR != 0 || BTR_VERSION_MINOR != 1 || BTR_VERSION_PATCH != 0
#error "compile this test against abi/v0.1.0/btr.h"
#endif

static int passed = 0;
static int failed = 0;

#define CHECK(cond)                                                                  \
  do {                                                                               \
    if (cond) {                                                                      \
      ++passed;                                                                      \
    } else {                                                                         \
      ++failed;                                                                      \
      fprintf(stderr, "%s:%d: check failed: %s (last error: %s)\n", __FILE__, __LINE__, \
              #cond, btr_last_error());                                              \
    }                                                                                \
  } while (0)

static int close_to(double got, double want) { return fabs(got - want) <= 1e-9 + 1e-6 * fabs(want); }

static void versions_and_statuses(void) {
  /* Same major version as the header: the library's SONAME promises compatibility. */
  const char *version = btr_version();
  CHECK(version != NULL && atoi(version) == BTR_VERSION_MAJOR);
  const char *dot = version ? strchr(version, '.') : NULL;
  CHECK(dot != NULL && atoi(dot + 1) >= BTR_VERSION_MINOR);
  CHECK(strcmp(btr_status_string(BTR_OK), "ok") == 0);
  CHECK(strcmp(btr_status_string(BTR_FINISHED), "finished") == 0);
  const btr_status errors[] = {BTR_ERROR_NULL_ARGUMENT, BTR_ERROR_INVALID_ARGUMENT, BTR_ERROR_SIZE_MISMATCH,
                               BTR_ERROR_IO,            BTR_ERROR_PARSE,            BTR_ERROR_NO_DEMONSTRATIONS,
                               BTR_ERROR_DEGENERATE,    BTR_ERROR_PANIC};
  for (size_t i = 0; i < sizeof errors / sizeof errors[0]; ++i) {
    CHECK(strstr(btr_status_string(errors[i]), "unknown") == NULL);
  }
}

/* The walk of a robot along a corridor: one demonstration, two sensors, one motor. */
static void model_in_code(void) {
  btr_channel channels[3] = {
      {"left", BTR_CHANNEL_SENSOR, 0.0, 2.0, 0.1, 1.0},
      {"right", BTR_CHANNEL_SENSOR, 0.0, 2.0, 0.1, 1.0},
      {"speed", BTR_CHANNEL_MOTOR, 0.0, 1.0, 0.0, 1.0},
  };
  btr_model *model = NULL;
  CHECK(btr_model_new(channels, 3, &model) == BTR_OK);
  if (model == NULL) return;
  CHECK(btr_model_set_param(model, "oversampling", 2.0) == BTR_OK);
  CHECK(btr_model_set_param_string(model, "observation_model", "cauchy") == BTR_OK);
  double value = 0.0;
  CHECK(btr_model_get_param(model, "oversampling", &value) == BTR_OK && value == 2.0);
  CHECK(btr_model_set_param(model, "alpha", 7.0) == BTR_ERROR_INVALID_ARGUMENT);
  CHECK(strstr(btr_last_error(), "alpha") != NULL);
  enum { SAMPLES = 12 };
  double sensors[SAMPLES * 2], motors[SAMPLES];
  for (int t = 0; t < SAMPLES; ++t) {
    sensors[2 * t] = 0.15 * t;
    sensors[2 * t + 1] = 2.0 - 0.15 * t;
    motors[t] = t < SAMPLES - 2 ? 1.0 : 0.0;
  }
  CHECK(btr_model_add_demo(model, sensors, motors, SAMPLES) == BTR_OK);
  CHECK(btr_model_add_demo(model, sensors, motors, 1) == BTR_ERROR_INVALID_ARGUMENT);
  CHECK(btr_model_sensor_count(model) == 2 && btr_model_motor_count(model) == 1);
  CHECK(btr_model_demo_count(model) == 1 && btr_model_demo_length(model, 0) == SAMPLES);
  CHECK(strcmp(btr_model_sensor_name(model, 1), "right") == 0);
  CHECK(strcmp(btr_model_motor_name(model, 0), "speed") == 0);

  btr_replay *replay = NULL;
  CHECK(btr_replay_new(model, &replay) == BTR_OK);
  btr_model_free(model); /* the replay keeps what it needs */
  if (replay == NULL) return;
  CHECK(btr_replay_demo_count(replay) == 1 && btr_replay_sensor_count(replay) == 2);
  CHECK(btr_replay_motor_count(replay) == 1 && btr_replay_demo_length(replay, 0) == SAMPLES);
  double command = -1.0, tau[SAMPLES], p = 0.0;
  btr_status status = BTR_OK;
  for (int t = 0; t < SAMPLES + 5; ++t) {
    int s = t < SAMPLES ? t : SAMPLES - 1;
    double obs[2] = {sensors[2 * s], t == 3 ? NAN : sensors[2 * s + 1]};
    status = btr_replay_step(replay, obs, 2, &command, 1);
    CHECK(status == BTR_OK || status == BTR_FINISHED);
    CHECK(command >= -1e-12 && command <= 1.0 + 1e-12); /* a convex mix of recorded commands */
  }
  /* At the end of the only demonstration: finished, the end's command (0). */
  CHECK(status == BTR_FINISHED && btr_replay_finished(replay) == 1);
  CHECK(btr_replay_end_probability(replay) > 0.9);
  CHECK(command < 0.2);
  CHECK(btr_replay_step_count(replay) == SAMPLES + 5);
  CHECK(btr_replay_trajectory_probabilities(replay, &p, 1) == BTR_OK && p == 1.0);
  CHECK(btr_replay_time_distribution(replay, 0, tau, SAMPLES) == BTR_OK);
  double sum = 0.0;
  for (int t = 0; t < SAMPLES; ++t) sum += tau[t];
  CHECK(fabs(sum - 1.0) < 1e-12);
  size_t demo = 7, sample = 0;
  CHECK(btr_replay_most_likely(replay, &demo, &sample) == BTR_OK && demo == 0 && sample >= SAMPLES - 3);

  /* Errors: nothing written, nothing changed. */
  double inf_obs[2] = {INFINITY, 1.0};
  command = 42.0;
  CHECK(btr_replay_step(replay, inf_obs, 2, &command, 1) == BTR_ERROR_INVALID_ARGUMENT);
  CHECK(btr_replay_step(replay, inf_obs, 3, &command, 1) == BTR_ERROR_SIZE_MISMATCH);
  CHECK(btr_replay_step(NULL, inf_obs, 2, &command, 1) == BTR_ERROR_NULL_ARGUMENT);
  CHECK(command == 42.0 && btr_replay_step_count(replay) == SAMPLES + 5);
  CHECK(btr_replay_reset(replay) == BTR_OK && btr_replay_step_count(replay) == 0);
  CHECK(btr_replay_finished(replay) == 0);
  btr_replay_free(replay);
  btr_replay_free(NULL);
  btr_model_free(NULL);
}

static void files_and_json(void) {
  btr_model *model = NULL;
  CHECK(btr_model_from_file("/nonexistent/demos.json", &model) == BTR_ERROR_IO && model == NULL);
  const char *broken = "{\"channels\": [}";
  CHECK(btr_model_from_json(broken, strlen(broken), &model) == BTR_ERROR_PARSE && model == NULL);
  const char *empty = "{\"channels\": [{\"name\": \"d\", \"kind\": \"sensor\", \"min\": 0, \"max\": 1, \"sigma\": 0.1},"
                      " {\"name\": \"v\", \"kind\": \"motor\", \"min\": 0, \"max\": 1}]}";
  CHECK(btr_model_from_json(empty, strlen(empty), &model) == BTR_OK);
  btr_replay *replay = NULL;
  CHECK(btr_replay_new(model, &replay) == BTR_ERROR_NO_DEMONSTRATIONS && replay == NULL);
  btr_model_free(model);
}

/* Every golden case replayed; the expected steps come from golden_to_text.py. */
static void golden(const char *listing) {
  FILE *list = fopen(listing, "r");
  CHECK(list != NULL);
  if (list == NULL) return;
  char json_path[4096], steps_path[4096];
  int cases = 0;
  while (fscanf(list, "%4095s %4095s", json_path, steps_path) == 2) {
    btr_model *model = NULL;
    btr_replay *replay = NULL;
    CHECK(btr_model_from_file(json_path, &model) == BTR_OK);
    CHECK(btr_replay_new(model, &replay) == BTR_OK);
    btr_model_free(model);
    FILE *steps = fopen(steps_path, "r");
    if (steps == NULL || replay == NULL) {
      CHECK(0);
      break;
    }
    size_t ns = 0;
    int mismatches = 0, count = 0;
    while (fscanf(steps, "%zu", &ns) == 1 && ns <= 64) {
      double obs[64], p_want[64], cmd_want[64], cmd[64], p[64], p_end = 0.0;
      char field[64];
      size_t n = 0, m = 0;
      int finished = 0;
      for (size_t k = 0; k < ns; ++k) {
        if (fscanf(steps, "%63s", field) != 1) break;
        obs[k] = strtod(field, NULL);
      }
      if (fscanf(steps, "%d %lf %zu", &finished, &p_end, &n) != 3 || n > 64) break;
      for (size_t i = 0; i < n; ++i)
        if (fscanf(steps, "%lf", &p_want[i]) != 1) break;
      if (fscanf(steps, "%zu", &m) != 1 || m > 64) break;
      for (size_t i = 0; i < m; ++i)
        if (fscanf(steps, "%lf", &cmd_want[i]) != 1) break;
      btr_status status = btr_replay_step(replay, obs, ns, cmd, m);
      int ok = status == (finished ? BTR_FINISHED : BTR_OK);
      ok = ok && btr_replay_trajectory_probabilities(replay, p, n) == BTR_OK;
      for (size_t i = 0; ok && i < n; ++i) ok = close_to(p[i], p_want[i]);
      for (size_t i = 0; ok && i < m; ++i) ok = close_to(cmd[i], cmd_want[i]);
      ok = ok && close_to(btr_replay_end_probability(replay), p_end);
      mismatches += !ok;
      ++count;
    }
    CHECK(count > 0 && mismatches == 0);
    fclose(steps);
    btr_replay_free(replay);
    ++cases;
  }
  fclose(list);
  printf("golden cases replayed through the 0.1.0 header: %d\n", cases);
  CHECK(cases > 0);
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s CASES.txt\n", argv[0]);
    return 2;
  }
  versions_and_statuses();
  model_in_code();
  files_and_json();
  golden(argv[1]);
  printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
