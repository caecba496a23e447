/* C tests of the btr interface: every function, every error code, the golden cases,
 * misuse (NULL, wrong sizes, inf, free order) and two replays stepping in parallel.
 * Usage: test_btr CASES.txt   (written by capi/tests/c/golden_to_text.py)
 * Prints "N passed, M failed" and exits non-zero on any failure. */
#define _POSIX_C_SOURCE 200809L /* mkdtemp, mkfifo */
#include <btr.h>

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "btr_check.h"

static int close_to(double got, double want) { return fabs(got - want) <= 1e-9 + 1e-6 * fabs(want); }

static int contains(const char *text, const char *part) { return text != NULL && strstr(text, part) != NULL; }

/* A two-sensor, one-motor model built without JSON. */
static btr_model *small_model(void) {
  btr_channel channels[3] = {
      {"left", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
      {"right", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
      {"speed", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 1.0},
  };
  btr_model *model = NULL;
  CHECK_STATUS(btr_model_new(channels, 3, &model), BTR_OK);
  const double sensors_a[8] = {0.1, 0.9, 0.2, 0.8, 0.3, 0.7, 0.4, 0.6};
  const double motors_a[4] = {1.0, 0.5, 0.0, -0.5};
  const double sensors_b[8] = {0.9, 0.1, 0.8, 0.2, 0.7, 0.3, 0.6, 0.4};
  const double motors_b[4] = {-1.0, -0.5, 0.0, 0.5};
  CHECK_STATUS(btr_model_add_demo(model, sensors_a, motors_a, 4), BTR_OK);
  CHECK_STATUS(btr_model_add_demo(model, sensors_b, motors_b, 4), BTR_OK);
  return model;
}

static void test_version_and_strings(void) {
  CHECK(strlen(btr_version()) >= 5);
  CHECK(contains(btr_status_string(BTR_OK), "ok"));
  CHECK(contains(btr_status_string(BTR_FINISHED), "finished"));
  const btr_status codes[] = {BTR_ERROR_NULL_ARGUMENT, BTR_ERROR_INVALID_ARGUMENT, BTR_ERROR_SIZE_MISMATCH,
                              BTR_ERROR_IO, BTR_ERROR_PARSE, BTR_ERROR_NO_DEMONSTRATIONS,
                              BTR_ERROR_DEGENERATE, BTR_ERROR_PANIC};
  for (size_t i = 0; i < sizeof codes / sizeof codes[0]; ++i) {
    CHECK(codes[i] < 0);
    CHECK(!contains(btr_status_string(codes[i]), "unknown"));
    for (size_t j = 0; j < i; ++j) CHECK(codes[i] != codes[j]);
  }
  CHECK(contains(btr_status_string(-999), "unknown"));
}

static void test_model_building(void) {
  btr_model *model = small_model();
  CHECK(btr_model_sensor_count(model) == 2);
  CHECK(btr_model_motor_count(model) == 1);
  CHECK(btr_model_demo_count(model) == 2);
  CHECK(btr_model_demo_length(model, 1) == 4);
  CHECK(btr_model_demo_length(model, 2) == 0);
  CHECK(strcmp(btr_model_sensor_name(model, 0), "left") == 0);
  CHECK(strcmp(btr_model_sensor_name(model, 1), "right") == 0);
  CHECK(strcmp(btr_model_motor_name(model, 0), "speed") == 0);
  CHECK(btr_model_sensor_name(model, 2) == NULL);
  CHECK(btr_model_motor_name(model, 1) == NULL);
  {
    /* The weights the library holds (SPEC §2), written only on success. */
    btr_channel weighted[3] = {
        {"a", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 0.25},
        {"b", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 0.0},
        {"m", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 7.0},
    };
    btr_model *w = NULL;
    CHECK_STATUS(btr_model_new(weighted, 3, &w), BTR_OK);
    double weight = -1.0;
    CHECK_STATUS(btr_model_sensor_weight(w, 0, &weight), BTR_OK);
    CHECK(weight == 0.25);
    CHECK_STATUS(btr_model_sensor_weight(w, 1, &weight), BTR_OK);
    CHECK(weight == 0.0);
    weight = -1.0;
    CHECK_STATUS(btr_model_sensor_weight(w, 2, &weight), BTR_ERROR_INVALID_ARGUMENT);
    CHECK(weight == -1.0 && contains(btr_last_error(), "sensor channel 2 does not exist"));
    CHECK_STATUS(btr_model_sensor_weight(NULL, 0, &weight), BTR_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(btr_model_sensor_weight(w, 0, NULL), BTR_ERROR_NULL_ARGUMENT);
    CHECK(weight == -1.0);
    CHECK_STATUS(btr_model_sensor_weight(model, 1, &weight), BTR_OK);
    CHECK(weight == 1.0);
    btr_model_free(w);
  }

  double value = 0.0;
  CHECK_STATUS(btr_model_get_param(model, "theta_tau", &value), BTR_OK);
  CHECK(value == 0.3);
  CHECK_STATUS(btr_model_set_param(model, "theta_tau", 0.5), BTR_OK);
  CHECK_STATUS(btr_model_get_param(model, "theta_tau", &value), BTR_OK);
  CHECK(value == 0.5);
  CHECK_STATUS(btr_model_set_param(model, "oversampling", 2.0), BTR_OK);
  CHECK_STATUS(btr_model_set_param_string(model, "observation_model", "cauchy"), BTR_OK);
  CHECK_STATUS(btr_model_set_param_string(model, "normalization", "none"), BTR_OK);

  /* Invalid values: named in the message, nothing changes. */
  CHECK_STATUS(btr_model_set_param(model, "theta_tau", -1.0), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "theta_tau"));
  CHECK_STATUS(btr_model_get_param(model, "theta_tau", &value), BTR_OK);
  CHECK(value == 0.5);
  CHECK_STATUS(btr_model_set_param(model, "oversampling", 2.5), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "oversampling"));
  CHECK_STATUS(btr_model_set_param(model, "alpha", NAN), BTR_ERROR_INVALID_ARGUMENT);
  CHECK_STATUS(btr_model_set_param(model, "no_such_parameter", 1.0), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "no_such_parameter"));
  /* A typo names the closest parameter; nothing changes. */
  CHECK_STATUS(btr_model_set_param(model, "theta_I", 0.5), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "btr_model_set_param"));
  CHECK(contains(btr_last_error(), "unknown parameter 'theta_I'; did you mean 'theta_i'?"));
  CHECK_STATUS(btr_model_set_param_string(model, "observaton_model", "gaussian"),
               BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "did you mean 'observation_model'?"));
  CHECK_STATUS(btr_model_get_param(model, "thetatau", &value), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "did you mean 'theta_tau'?"));
  CHECK_STATUS(btr_model_get_param(model, "theta_i", &value), BTR_OK);
  CHECK(value == 1e-8);
  CHECK_STATUS(btr_model_set_param_string(model, "observation_model", "laplace"), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "laplace"));
  CHECK_STATUS(btr_model_get_param(model, "normalization", &value), BTR_ERROR_INVALID_ARGUMENT);

  /* Bad demonstrations: nothing added. */
  const double one_sample[2] = {0.5, 0.5};
  const double one_motor[1] = {0.0};
  CHECK_STATUS(btr_model_add_demo(model, one_sample, one_motor, 1), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "at least 2 samples"));
  const double with_nan[4] = {0.5, NAN, 0.5, 0.5};
  const double two_motors[2] = {0.0, 0.0};
  CHECK_STATUS(btr_model_add_demo(model, with_nan, two_motors, 2), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "right"));
  CHECK(btr_model_demo_count(model) == 2);
  btr_model_free(model);

  /* Channel descriptions that SPEC §2 rejects. */
  btr_model *bad = NULL;
  btr_channel no_motor[1] = {{"left", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0}};
  CHECK_STATUS(btr_model_new(no_motor, 1, &bad), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "motor"));
  btr_channel duplicate[3] = {{"x", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
                              {"x", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
                              {"v", BTR_CHANNEL_MOTOR, 0.0, 1.0, 0.0, 1.0}};
  CHECK_STATUS(btr_model_new(duplicate, 3, &bad), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "duplicate"));
  btr_channel bad_sigma[2] = {{"x", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.0, 1.0}, {"v", BTR_CHANNEL_MOTOR, 0.0, 1.0, 0.0, 1.0}};
  CHECK_STATUS(btr_model_new(bad_sigma, 2, &bad), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "sigma"));
  btr_channel bad_kind[2] = {{"x", 7, 0.0, 1.0, 0.1, 1.0}, {"v", BTR_CHANNEL_MOTOR, 0.0, 1.0, 0.0, 1.0}};
  CHECK_STATUS(btr_model_new(bad_kind, 2, &bad), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "kind"));
  CHECK(bad == NULL);
}

/* The parameter list: every name is one the model takes, as its kind says; past the
   end a name is NULL and a kind is an error that writes nothing. */
static void test_parameters(void) {
  btr_model *model = small_model();
  const size_t count = btr_param_count();
  CHECK(count >= 12);
  for (size_t i = 0; i < count; ++i) {
    const char *name = btr_param_name(i);
    CHECK(name != NULL && name[0] != '\0');
    if (name == NULL) continue;
    for (size_t j = 0; j < i; ++j) CHECK(strcmp(btr_param_name(j), name) != 0);
    CHECK(btr_param_name(i) == name); /* static storage: the same text every time */
    btr_param_type kind = -1;
    CHECK_STATUS(btr_param_kind(i, &kind), BTR_OK);
    double value = NAN;
    if (kind == BTR_PARAM_STRING) {
      CHECK_STATUS(btr_model_get_param(model, name, &value), BTR_ERROR_INVALID_ARGUMENT);
      CHECK(contains(btr_last_error(), "set as a string"));
      CHECK_STATUS(btr_model_set_param_string(model, name, "no-such-word"), BTR_ERROR_INVALID_ARGUMENT);
      CHECK(contains(btr_last_error(), name));
    } else {
      CHECK(kind == BTR_PARAM_REAL || kind == BTR_PARAM_INTEGER);
      CHECK_STATUS(btr_model_get_param(model, name, &value), BTR_OK);
      CHECK_STATUS(btr_model_set_param(model, name, value), BTR_OK);
      if (kind == BTR_PARAM_INTEGER) {
        CHECK(value == floor(value));
        CHECK_STATUS(btr_model_set_param(model, name, value + 0.5), BTR_ERROR_INVALID_ARGUMENT);
      }
    }
  }
  CHECK(strcmp(btr_param_name(0), "theta_tau") == 0);
  CHECK(btr_param_name(count) == NULL);
  CHECK(btr_param_name((size_t)-1) == NULL);
  btr_param_type kind = 42;
  CHECK_STATUS(btr_param_kind(count, &kind), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "past the end"));
  CHECK_STATUS(btr_param_kind((size_t)-1, &kind), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(kind == 42);
  CHECK_STATUS(btr_param_kind(0, NULL), BTR_ERROR_NULL_ARGUMENT);
  btr_model_free(model);
}

static void test_files_and_json(void) {
  btr_model *model = NULL;
  CHECK_STATUS(btr_model_from_file("/nonexistent/demos.json", &model), BTR_ERROR_IO);
  CHECK(contains(btr_last_error(), "/nonexistent/demos.json"));
  CHECK(model == NULL);
  const char *broken = "{\"channels\": [";
  CHECK_STATUS(btr_model_from_json(broken, strlen(broken), &model), BTR_ERROR_PARSE);
  CHECK(contains(btr_last_error(), "line"));
  const char *no_demos =
      "{\"channels\": [{\"name\": \"s\", \"kind\": \"sensor\", \"min\": 0, \"max\": 1, \"sigma\": 0.1},"
      " {\"name\": \"m\", \"kind\": \"motor\", \"min\": 0, \"max\": 1}]}";
  /* Only the first len bytes count: the document need not be NUL-terminated. */
  char buffer[512];
  size_t len = strlen(no_demos);
  memcpy(buffer, no_demos, len);
  buffer[len] = 'x';
  CHECK_STATUS(btr_model_from_json(buffer, len, &model), BTR_OK);
  CHECK(btr_model_demo_count(model) == 0);
  btr_replay *replay = NULL;
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_ERROR_NO_DEMONSTRATIONS);
  CHECK(replay == NULL);
  const char *bad_param =
      "{\"channels\": [{\"name\": \"s\", \"kind\": \"sensor\", \"min\": 0, \"max\": 1, \"sigma\": 0.1},"
      " {\"name\": \"m\", \"kind\": \"motor\", \"min\": 0, \"max\": 1}], \"params\": {\"alpha\": 2}}";
  btr_model *other = NULL;
  CHECK_STATUS(btr_model_from_json(bad_param, strlen(bad_param), &other), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "alpha"));
  CHECK(other == NULL);
  btr_model_free(model);
}

static void test_null_arguments(void) {
  btr_model *model = small_model();
  btr_replay *replay = NULL;
  double obs[2] = {0.1, 0.9};
  double cmd[1] = {42.0};
  size_t a = 0, b = 0;
  double p[2];
  CHECK_STATUS(btr_model_from_file(NULL, &model), BTR_ERROR_NULL_ARGUMENT);
  CHECK(contains(btr_last_error(), "path"));
  CHECK_STATUS(btr_model_from_file("x.json", NULL), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_from_json(NULL, 3, &model), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_from_json("{}", 2, NULL), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_new(NULL, 2, &model), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_set_param(NULL, "alpha", 0.1), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_set_param(model, NULL, 0.1), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_set_param_string(model, "normalization", NULL), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_get_param(model, "alpha", NULL), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_add_demo(NULL, obs, cmd, 1), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_add_demo(model, NULL, cmd, 2), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_add_demo(model, obs, NULL, 2), BTR_ERROR_NULL_ARGUMENT);
  CHECK(btr_model_sensor_count(NULL) == 0);
  CHECK(btr_model_motor_count(NULL) == 0);
  CHECK(btr_model_demo_count(NULL) == 0);
  CHECK(btr_model_demo_length(NULL, 0) == 0);
  CHECK(btr_model_sensor_name(NULL, 0) == NULL);
  CHECK(btr_model_motor_name(NULL, 0) == NULL);
  CHECK_STATUS(btr_replay_new(NULL, &replay), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_new(model, NULL), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_OK);
  CHECK_STATUS(btr_replay_step(NULL, obs, 2, cmd, 1), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_step(replay, NULL, 2, cmd, 1), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_step(replay, obs, 2, NULL, 1), BTR_ERROR_NULL_ARGUMENT);
  CHECK(contains(btr_last_error(), "command"));
  CHECK(btr_replay_step_count(replay) == 0);
  CHECK_STATUS(btr_replay_trajectory_probabilities(NULL, p, 2), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_trajectory_probabilities(replay, NULL, 2), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_time_distribution(NULL, 0, p, 2), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_most_likely(NULL, &a, &b), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_most_likely(replay, NULL, &b), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_most_likely(replay, &a, NULL), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_replay_reset(NULL), BTR_ERROR_NULL_ARGUMENT);
  CHECK(btr_replay_finished(NULL) == 0);
  CHECK(isnan(btr_replay_end_probability(NULL)));
  CHECK(isnan(btr_replay_surprise(NULL)));
  CHECK(btr_replay_lost(NULL) == 0);
  CHECK(isnan(btr_replay_lost_statistic(NULL)));
  CHECK(btr_replay_demo_count(NULL) == 0);
  CHECK(btr_replay_sensor_count(NULL) == 0);
  CHECK(btr_replay_motor_count(NULL) == 0);
  CHECK(btr_replay_demo_length(NULL, 0) == 0);
  CHECK(btr_replay_step_count(NULL) == 0);
  btr_model_free(NULL);
  btr_replay_free(NULL);
  btr_replay_free(replay);
  btr_model_free(model);
}

static void test_stepping_and_queries(void) {
  btr_model *model = small_model();
  btr_replay *replay = NULL;
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_OK);
  CHECK(btr_replay_demo_count(replay) == 2);
  CHECK(btr_replay_sensor_count(replay) == 2);
  CHECK(btr_replay_motor_count(replay) == 1);
  CHECK(btr_replay_demo_length(replay, 0) == 4);
  CHECK(btr_replay_finished(replay) == 0);

  double p[2] = {-1.0, -1.0};
  CHECK_STATUS(btr_replay_trajectory_probabilities(replay, p, 2), BTR_OK);
  CHECK(p[0] == 0.5 && p[1] == 0.5);

  /* Wrong sizes: size mismatch, nothing written, nothing changed. */
  double obs[2] = {0.1, 0.9};
  double cmd[2] = {42.0, 42.0};
  CHECK_STATUS(btr_replay_step(replay, obs, 1, cmd, 1), BTR_ERROR_SIZE_MISMATCH);
  CHECK(contains(btr_last_error(), "sensors"));
  CHECK_STATUS(btr_replay_step(replay, obs, 2, cmd, 2), BTR_ERROR_SIZE_MISMATCH);
  CHECK(cmd[0] == 42.0);
  CHECK_STATUS(btr_replay_trajectory_probabilities(replay, p, 3), BTR_ERROR_SIZE_MISMATCH);

  /* ±inf is an error naming the sensor; the state does not move. */
  double inf_obs[2] = {INFINITY, 0.5};
  CHECK_STATUS(btr_replay_step(replay, inf_obs, 2, cmd, 1), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "left"));
  inf_obs[0] = -INFINITY;
  CHECK_STATUS(btr_replay_step(replay, inf_obs, 2, cmd, 1), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(cmd[0] == 42.0);
  CHECK(btr_replay_step_count(replay) == 0);

  /* Demonstration A is (left rising, right falling): following it selects A. */
  const double run[4][2] = {{0.1, 0.9}, {0.2, 0.8}, {0.3, 0.7}, {0.4, 0.6}};
  btr_status status = BTR_OK;
  for (int t = 0; t < 4; ++t) {
    status = btr_replay_step(replay, run[t], 2, cmd, 1);
    CHECK(status == BTR_OK || status == BTR_FINISHED);
    CHECK(!isnan(cmd[0]) && cmd[0] >= -1.0 && cmd[0] <= 1.0);
  }
  CHECK(btr_replay_step_count(replay) == 4);
  CHECK_STATUS(btr_replay_trajectory_probabilities(replay, p, 2), BTR_OK);
  CHECK(p[0] > 0.99 && fabs(p[0] + p[1] - 1.0) < 1e-12);
  size_t demo = 9, sample = 9;
  CHECK_STATUS(btr_replay_most_likely(replay, &demo, &sample), BTR_OK);
  CHECK(demo == 0);
  CHECK(sample >= 2);
  double tau[4];
  CHECK_STATUS(btr_replay_time_distribution(replay, 0, tau, 4), BTR_OK);
  CHECK(fabs(tau[0] + tau[1] + tau[2] + tau[3] - 1.0) < 1e-12);
  CHECK_STATUS(btr_replay_time_distribution(replay, 0, tau, 3), BTR_ERROR_SIZE_MISMATCH);
  CHECK_STATUS(btr_replay_time_distribution(replay, 5, tau, 4), BTR_ERROR_INVALID_ARGUMENT);
  double end = btr_replay_end_probability(replay);
  CHECK(end > 0.9); /* every sample is within end_steps = 10 of the end */
  CHECK(btr_replay_finished(replay) == (status == BTR_FINISHED));
  CHECK(status == BTR_FINISHED);

  /* Missing readings (NaN) are a time update on the remaining sensors. */
  const double missing[2] = {NAN, NAN};
  CHECK_STATUS(btr_replay_step(replay, missing, 2, cmd, 1), BTR_FINISHED);

  CHECK_STATUS(btr_replay_reset(replay), BTR_OK);
  CHECK(btr_replay_step_count(replay) == 0);
  CHECK(btr_replay_finished(replay) == 0);
  CHECK_STATUS(btr_replay_trajectory_probabilities(replay, p, 2), BTR_OK);
  CHECK(p[0] == 0.5);
  btr_replay_free(replay);
  btr_model_free(model);
}

/* The surprise and the lost detector (SPEC §15, §16): off without a threshold, found
   lost on readings no demonstration shows, untouched by a failed step and by a step
   without readings, cleared by a reset and by removing the threshold (NaN). */
static void test_lost_detector(void) {
  btr_model *model = small_model();
  double value = 0.0;
  CHECK_STATUS(btr_model_get_param(model, "lost_threshold", &value), BTR_OK);
  CHECK(isnan(value));
  CHECK_STATUS(btr_model_set_param(model, "lost_window", 2), BTR_OK);
  CHECK_STATUS(btr_model_set_param(model, "lost_threshold", INFINITY), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "lost_threshold"));
  CHECK_STATUS(btr_model_set_param(model, "lost_window", 0), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(contains(btr_last_error(), "lost_window"));
  btr_replay *plain = NULL;
  CHECK_STATUS(btr_replay_new(model, &plain), BTR_OK);
  CHECK_STATUS(btr_model_set_param(model, "lost_threshold", 3.0), BTR_OK);
  CHECK_STATUS(btr_model_get_param(model, "lost_threshold", &value), BTR_OK);
  CHECK(value == 3.0);
  btr_replay *replay = NULL;
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_OK);
  CHECK(btr_replay_surprise(replay) == 0.0 && btr_replay_lost(replay) == 0);
  CHECK(btr_replay_lost_statistic(replay) == 0.0);

  const double run[3][2] = {{0.1, 0.9}, {0.2, 0.8}, {0.3, 0.7}};
  double cmd[1];
  for (int t = 0; t < 3; ++t) {
    CHECK(btr_replay_step(replay, run[t], 2, cmd, 1) >= 0);
    CHECK(btr_replay_step(plain, run[t], 2, cmd, 1) >= 0);
    CHECK(btr_replay_surprise(replay) < 0.0); /* densities above 1: well explained */
    CHECK(btr_replay_surprise(replay) == btr_replay_surprise(plain));
    CHECK(btr_replay_lost(replay) == 0);
  }
  /* Readings no demonstration shows. */
  const double away[2] = {0.0, 0.0};
  for (int t = 0; t < 2; ++t) {
    CHECK(btr_replay_step(replay, away, 2, cmd, 1) >= 0);
    CHECK(btr_replay_step(plain, away, 2, cmd, 1) >= 0);
    CHECK(btr_replay_surprise(replay) > 3.0);
  }
  CHECK(btr_replay_lost(replay) == 1);
  CHECK(btr_replay_lost_statistic(replay) > 3.0);
  CHECK(btr_replay_lost(plain) == 0); /* no threshold: never lost */
  CHECK(btr_replay_lost_statistic(plain) == btr_replay_lost_statistic(replay));

  /* A failed step and a step without readings leave the detector as it was. */
  double surprise = btr_replay_surprise(replay);
  double statistic = btr_replay_lost_statistic(replay);
  const double bad[2] = {INFINITY, 0.5};
  CHECK_STATUS(btr_replay_step(replay, bad, 2, cmd, 1), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(btr_replay_surprise(replay) == surprise && btr_replay_lost_statistic(replay) == statistic);
  CHECK(btr_replay_lost(replay) == 1);
  const double missing[2] = {NAN, NAN};
  CHECK(btr_replay_step(replay, missing, 2, cmd, 1) >= 0);
  CHECK(btr_replay_surprise(replay) == 0.0 && btr_replay_lost_statistic(replay) == statistic);
  CHECK(btr_replay_lost(replay) == 1);

  CHECK_STATUS(btr_replay_reset(replay), BTR_OK);
  CHECK(btr_replay_surprise(replay) == 0.0 && btr_replay_lost(replay) == 0);
  CHECK(btr_replay_lost_statistic(replay) == 0.0);

  /* NaN removes the threshold; replays made before keep theirs. */
  CHECK_STATUS(btr_model_set_param(model, "lost_threshold", NAN), BTR_OK);
  CHECK_STATUS(btr_model_get_param(model, "lost_threshold", &value), BTR_OK);
  CHECK(isnan(value));
  btr_replay *cleared = NULL;
  CHECK_STATUS(btr_replay_new(model, &cleared), BTR_OK);
  for (int t = 0; t < 4; ++t) {
    CHECK(btr_replay_step(cleared, away, 2, cmd, 1) >= 0);
    CHECK(btr_replay_step(replay, away, 2, cmd, 1) >= 0);
  }
  CHECK(btr_replay_lost(cleared) == 0 && btr_replay_lost(replay) == 1);
  btr_replay_free(cleared);
  btr_replay_free(replay);
  btr_replay_free(plain);
  btr_model_free(model);
}

/* The calibration (SPEC §17): a threshold from held-out demonstrations, set on the model
   and written out; a set that cannot be calibrated fails and changes nothing. */
static void test_calibration(void) {
  btr_channel channels[2] = {
      {"d", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
      {"v", BTR_CHANNEL_MOTOR, 0.0, 1.0, 0.0, 1.0},
  };
  btr_model *model = NULL;
  CHECK_STATUS(btr_model_new(channels, 2, &model), BTR_OK);
  double h = -1.0, value = 0.0;
  const double start[2] = {0.5, 0.5};
  CHECK_STATUS(btr_model_add_demo(model, start, start, 2), BTR_OK);
  /* one demonstration: nothing to hold out */
  CHECK_STATUS(btr_model_calibrate(model, 1, &h), BTR_ERROR_NO_DEMONSTRATIONS);
  CHECK(contains(btr_last_error(), "btr_model_calibrate") && h == -1.0);
  btr_model_free(model);
  model = NULL;
  CHECK_STATUS(btr_model_new(channels, 2, &model), BTR_OK);
  const double speeds[5] = {1.0, 0.9, 1.1, 0.95, 1.05};
  for (int k = 0; k < 5; ++k) {
    double sensors[30], motors[30];
    for (int t = 0; t < 30; ++t) {
      sensors[t] = t * 0.03 * speeds[k] > 1.0 ? 1.0 : t * 0.03 * speeds[k];
      motors[t] = 1.0 - sensors[t];
    }
    CHECK_STATUS(btr_model_add_demo(model, sensors, motors, 30), BTR_OK);
  }
  CHECK_STATUS(btr_model_set_param(model, "lost_window", 40), BTR_OK);
  CHECK_STATUS(btr_model_calibrate(model, 0, &h), BTR_ERROR_NO_DEMONSTRATIONS);
  CHECK(contains(btr_last_error(), "window") && h == -1.0);
  CHECK_STATUS(btr_model_get_param(model, "lost_threshold", &value), BTR_OK);
  CHECK(isnan(value));
  CHECK_STATUS(btr_model_calibrate(NULL, 1, &h), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_calibrate(model, 1, NULL), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_set_param(model, "lost_window", 3), BTR_OK);
  CHECK_STATUS(btr_model_calibrate(model, 1, &h), BTR_OK);
  CHECK(isfinite(h));
  CHECK_STATUS(btr_model_get_param(model, "lost_threshold", &value), BTR_OK);
  CHECK(value == h);
  double again = 0.0;
  CHECK_STATUS(btr_model_calibrate(model, 2, &again), BTR_OK);
  CHECK(again == h); /* the same for every thread count */
  /* a demonstration's own run is tracking; readings none shows are found lost */
  btr_replay *replay = NULL;
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_OK);
  double cmd[1];
  for (int t = 0; t < 20; ++t) {
    const double z[1] = {t * 0.03};
    CHECK(btr_replay_step(replay, z, 1, cmd, 1) >= 0);
    CHECK(btr_replay_lost(replay) == 0);
  }
  const double away[1] = {0.0};
  for (int t = 0; t < 5; ++t) CHECK(btr_replay_step(replay, away, 1, cmd, 1) >= 0);
  CHECK(btr_replay_lost(replay) == 1);
  btr_replay_free(replay);
  btr_model_free(model);
}

static void test_lifetimes(void) {
  btr_model *model = small_model();
  btr_replay *first = NULL;
  CHECK_STATUS(btr_replay_new(model, &first), BTR_OK);
  /* Adding a demonstration after a replay exists does not change that replay. */
  const double sensors[4] = {0.5, 0.5, 0.5, 0.5};
  const double motors[2] = {0.0, 0.0};
  CHECK_STATUS(btr_model_add_demo(model, sensors, motors, 2), BTR_OK);
  CHECK(btr_model_demo_count(model) == 3);
  CHECK(btr_replay_demo_count(first) == 2);
  btr_replay *second = NULL;
  CHECK_STATUS(btr_replay_new(model, &second), BTR_OK);
  CHECK(btr_replay_demo_count(second) == 3);
  /* Freeing the model first: the replays live on. */
  btr_model_free(model);
  const double obs[2] = {0.2, 0.8};
  double cmd[1];
  CHECK(btr_replay_step(first, obs, 2, cmd, 1) >= 0);
  CHECK(btr_replay_step(second, obs, 2, cmd, 1) >= 0);
  btr_replay_free(first);
  btr_replay_free(second);
}

/* Two replays stepping at once on two threads give the same results as one after the other. */
struct worker {
  btr_replay *replay;
  double commands[200];
  int errors;
};

static void *run_worker(void *arg) {
  struct worker *w = arg;
  for (int t = 0; t < 200; ++t) {
    double obs[2] = {0.1 + 0.003 * t, 0.9 - 0.003 * t};
    if (btr_replay_step(w->replay, obs, 2, &w->commands[t], 1) < 0) ++w->errors;
  }
  return NULL;
}

static void test_threads(void) {
  btr_model *model = small_model();
  struct worker w[3];
  memset(w, 0, sizeof w);
  for (int i = 0; i < 3; ++i) CHECK_STATUS(btr_replay_new(model, &w[i].replay), BTR_OK);
  pthread_t threads[2];
  for (int i = 0; i < 2; ++i) CHECK(pthread_create(&threads[i], NULL, run_worker, &w[i]) == 0);
  /* Const queries on the shared model meanwhile. */
  for (int k = 0; k < 1000; ++k) CHECK(btr_model_sensor_count(model) == 2);
  for (int i = 0; i < 2; ++i) CHECK(pthread_join(threads[i], NULL) == 0);
  run_worker(&w[2]);
  for (int i = 0; i < 3; ++i) CHECK(w[i].errors == 0);
  CHECK(memcmp(w[0].commands, w[2].commands, sizeof w[0].commands) == 0);
  CHECK(memcmp(w[1].commands, w[2].commands, sizeof w[1].commands) == 0);
  for (int i = 0; i < 3; ++i) btr_replay_free(w[i].replay);
  btr_model_free(model);
}

/* Every golden case: the case file is a demo set; the steps come from its text form. */
static void test_golden(const char *listing) {
  FILE *list = fopen(listing, "r");
  CHECK(list != NULL);
  if (list == NULL) return;
  char json_path[4096], steps_path[4096];
  int cases = 0;
  while (fscanf(list, "%4095s %4095s", json_path, steps_path) == 2) {
    ++cases;
    btr_model *model = NULL;
    btr_replay *replay = NULL;
    CHECK_STATUS(btr_model_from_file(json_path, &model), BTR_OK);
    CHECK_STATUS(btr_replay_new(model, &replay), BTR_OK);
    FILE *steps = fopen(steps_path, "r");
    CHECK(steps != NULL);
    if (steps == NULL || replay == NULL) break;
    size_t ns = 0;
    int step = 0, case_failures = 0;
    while (fscanf(steps, "%zu", &ns) == 1) {
      double obs[64], p_want[64], cmd_want[64], cmd[64], p[64];
      char field[64];
      size_t n = 0, m = 0;
      int finished = 0;
      double p_end = 0.0;
      for (size_t k = 0; k < ns; ++k) {
        if (fscanf(steps, "%63s", field) != 1) break;
        obs[k] = strtod(field, NULL); /* "nan" reads as NaN: a missing reading */
      }
      if (fscanf(steps, "%d %lf %zu", &finished, &p_end, &n) != 3) break;
      for (size_t i = 0; i < n; ++i)
        if (fscanf(steps, "%lf", &p_want[i]) != 1) break;
      if (fscanf(steps, "%zu", &m) != 1) break;
      for (size_t i = 0; i < m; ++i)
        if (fscanf(steps, "%lf", &cmd_want[i]) != 1) break;
      btr_status status = btr_replay_step(replay, obs, ns, cmd, m);
      int ok = status == (finished ? BTR_FINISHED : BTR_OK);
      ok = ok && btr_replay_trajectory_probabilities(replay, p, n) == BTR_OK;
      for (size_t i = 0; ok && i < n; ++i) ok = close_to(p[i], p_want[i]);
      for (size_t i = 0; ok && i < m; ++i) ok = close_to(cmd[i], cmd_want[i]);
      ok = ok && close_to(btr_replay_end_probability(replay), p_end);
      ok = ok && btr_replay_finished(replay) == finished;
      if (!ok) {
        ++case_failures;
        fprintf(stderr, "%s step %d: mismatch (status %d: %s)\n", json_path, step, status, btr_last_error());
      }
      ++step;
    }
    CHECK(step > 0);
    CHECK(case_failures == 0);
    fclose(steps);
    btr_replay_free(replay);
    btr_model_free(model);
  }
  fclose(list);
  printf("golden cases replayed: %d\n", cases);
  CHECK(cases > 0);
}

/* Writes `text` to `path`; 1 on success. */
static int write_text(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  if (f == NULL) return 0;
  int ok = fputs(text, f) >= 0;
  return fclose(f) == 0 && ok;
}

/* Parameters cannot lift the caps: an oversampling that makes 10^10 latent cells is
   accepted by set_param (the model has no replay yet) and refused by replay_new with
   the cap's name, without writing `out`; an allocation failure would be a status too. */
static void test_replay_caps(void) {
  btr_channel channels[2] = {
      {"d", BTR_CHANNEL_SENSOR, 0.0, 1.0, 0.1, 1.0},
      {"v", BTR_CHANNEL_MOTOR, -1.0, 1.0, 0.0, 1.0},
  };
  btr_model *model = NULL;
  CHECK_STATUS(btr_model_new(channels, 2, &model), BTR_OK);
  enum { SAMPLES = 100000 };
  double *sensors = malloc(SAMPLES * sizeof *sensors);
  double *motors = malloc(SAMPLES * sizeof *motors);
  for (int t = 0; t < SAMPLES; ++t) {
    sensors[t] = (double)t / SAMPLES;
    motors[t] = 0.5;
  }
  CHECK_STATUS(btr_model_add_demo(model, sensors, motors, SAMPLES), BTR_OK);
  free(sensors);
  free(motors);
  CHECK_STATUS(btr_model_set_param(model, "oversampling", 1e5), BTR_OK);
  btr_replay *replay = (btr_replay *)&replay; /* must stay as it is */
  btr_replay *const untouched = replay;
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(replay == untouched);
  CHECK(contains(btr_last_error(), "max_latent_cells = 100000000"));
  CHECK(contains(btr_last_error(), "10000000000 latent cells"));
  /* The work of a step at worst: 100,000 × 300 cells is under max_latent_cells, but
     with a window of about 600 cells its prediction alone is above max_step_work. */
  CHECK_STATUS(btr_model_set_param(model, "oversampling", 300), BTR_OK);
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_ERROR_INVALID_ARGUMENT);
  CHECK(replay == untouched);
  CHECK(contains(btr_last_error(), "max_step_work = 2000000000"));
  CHECK(contains(btr_last_error(), "prediction"));
  CHECK_STATUS(btr_model_set_param(model, "oversampling", 3), BTR_OK);
  CHECK_STATUS(btr_replay_new(model, &replay), BTR_OK);
  btr_replay_free(replay);
  btr_model_free(model);
}

/* btr_model_from_file_confined: `file` entries inside the demo set's folder load, one
   that leaves it (`..`) or is absolute is BTR_ERROR_IO; btr_model_from_file still
   follows them. */
static void test_confined_files(void) {
  char root[] = "/tmp/btr-c-confined-XXXXXX";
  CHECK(mkdtemp(root) != NULL);
  char set_dir[256], path[512], outside[512];
  snprintf(set_dir, sizeof set_dir, "%s/set", root);
  CHECK(mkdir(set_dir, 0700) == 0);
  const char *run = "d,v\n0.1,0.5\n0.5,0\n0.9,-0.5\n";
  snprintf(path, sizeof path, "%s/run.csv", set_dir);
  CHECK(write_text(path, run));
  snprintf(outside, sizeof outside, "%s/outside.csv", root);
  CHECK(write_text(outside, run));
  const char *head = "{\"channels\": [{\"name\": \"d\", \"kind\": \"sensor\", \"min\": 0, "
                     "\"max\": 1, \"sigma\": 0.1}, {\"name\": \"v\", \"kind\": \"motor\", "
                     "\"min\": -1, \"max\": 1}], \"demos\": [{\"file\": \"";
  const char *files[3] = {"run.csv", "../outside.csv", outside};
  for (int i = 0; i < 3; ++i) {
    char json[2048];
    snprintf(json, sizeof json, "%s%s\"}]}", head, files[i]);
    snprintf(path, sizeof path, "%s/demos.json", set_dir);
    CHECK(write_text(path, json));
    btr_model *model = NULL;
    CHECK_STATUS(btr_model_from_file(path, &model), BTR_OK);
    btr_model_free(model);
    model = NULL;
    if (i == 0) {
      CHECK_STATUS(btr_model_from_file_confined(path, &model), BTR_OK);
      CHECK(model != NULL && btr_model_demo_count(model) == 1);
      btr_model_free(model);
    } else {
      CHECK_STATUS(btr_model_from_file_confined(path, &model), BTR_ERROR_IO);
      CHECK(model == NULL);
      /* `..` above the folder is outside it; an absolute path is never read. */
      CHECK(contains(btr_last_error(), i == 1 ? "outside the demo set's folder" : "absolute path"));
      CHECK(contains(btr_last_error(), "confine_files"));
    }
  }
  btr_model *model = NULL;
  CHECK_STATUS(btr_model_from_file_confined(NULL, &model), BTR_ERROR_NULL_ARGUMENT);
  CHECK_STATUS(btr_model_from_file_confined(path, NULL), BTR_ERROR_NULL_ARGUMENT);
  /* A FIFO as the demo set: refused at once, not waited on. */
  char fifo[512];
  snprintf(fifo, sizeof fifo, "%s/fifo.json", root);
  CHECK(mkfifo(fifo, 0600) == 0);
  CHECK_STATUS(btr_model_from_file(fifo, &model), BTR_ERROR_IO);
  CHECK_STATUS(btr_model_from_file_confined(fifo, &model), BTR_ERROR_IO);
  CHECK(contains(btr_last_error(), "FIFO"));
  unlink(fifo);
  unlink(outside);
  snprintf(path, sizeof path, "%s/run.csv", set_dir);
  unlink(path);
  snprintf(path, sizeof path, "%s/demos.json", set_dir);
  unlink(path);
  rmdir(set_dir);
  rmdir(root);
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s CASES.txt\n", argv[0]);
    return 2;
  }
  test_version_and_strings();
  test_model_building();
  test_parameters();
  test_files_and_json();
  test_null_arguments();
  test_stepping_and_queries();
  test_lost_detector();
  test_calibration();
  test_lifetimes();
  test_threads();
  test_replay_caps();
  test_confined_files();
  test_golden(argv[1]);
  printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
