/* Thread-sanitizer test of the C interface's thread rules (SPEC §11): two replays made
 * from one shared model step in parallel threads while other threads make replays from
 * it and query it through const functions; each thread's btr_last_error() is its own.
 * Built with -fsanitize=thread; run against the library as installed, and against one
 * built with -Zsanitizer=thread, which is what lets TSan see the library's own memory
 * accesses. Prints "N passed, M failed"; TSan reports races on stderr and exits 66.
 * Usage: tsan_threads STEPS THREADS...   (THREADS: the models' `threads` parameter, one run each;
 * 2 and more give every replay a pool of worker threads inside the library, whose
 * hand-offs TSan can only follow when the library is instrumented too)
 *        tsan_threads STEPS misuse        (the positive control: two threads step the
 * same replay, which the rules forbid; TSan must report it) */
#include <btr.h>

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* GCC's TSan runtime predates these entry points, which LLVM (and so rustc) emits for
 * memory copies in instrumented code: forward them to the C functions, which the
 * runtime intercepts and checks. The instrumented library binds to them at load time
 * (the program exports them). An uninstrumented library never calls them. */
void *__tsan_memcpy(void *dst, const void *src, size_t n) { return memcpy(dst, src, n); }
void *__tsan_memmove(void *dst, const void *src, size_t n) { return memmove(dst, src, n); }
void *__tsan_memset(void *dst, int c, size_t n) { return memset(dst, c, n); }

static int passed = 0;
static int failed = 0;
static pthread_mutex_t count_lock = PTHREAD_MUTEX_INITIALIZER;

#define CHECK(cond)                                                                \
  do {                                                                             \
    int ok_ = (cond);                                                              \
    pthread_mutex_lock(&count_lock);                                               \
    if (ok_) {                                                                     \
      ++passed;                                                                    \
    } else {                                                                       \
      ++failed;                                                                    \
      fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);    \
    }                                                                              \
    pthread_mutex_unlock(&count_lock);                                             \
  } while (0)

enum { SENSORS = 3, MOTORS = 2, DEMOS = 6, SAMPLES = 150 };

/* Six demonstrations of three sensors, built through the C interface. */
static btr_model *make_model(double threads) {
  btr_channel channels[SENSORS + MOTORS] = {
      {"front", BTR_CHANNEL_SENSOR, 0.0, 4.0, 0.2, 1.0},
      {"left", BTR_CHANNEL_SENSOR, 0.0, 4.0, 0.2, 1.0},
      {"right", BTR_CHANNEL_SENSOR, 0.0, 4.0, 0.2, 0.5},
      {"linear", BTR_CHANNEL_MOTOR, -0.5, 0.5, 0.0, 1.0},
      {"angular", BTR_CHANNEL_MOTOR, -1.5, 1.5, 0.0, 1.0},
  };
  btr_model *model = NULL;
  if (btr_model_new(channels, SENSORS + MOTORS, &model) != BTR_OK) return NULL;
  if (btr_model_set_param(model, "threads", threads) != BTR_OK) return NULL;
  static double sensors[SAMPLES * SENSORS], motors[SAMPLES * MOTORS];
  for (int i = 0; i < DEMOS; ++i) {
    for (int t = 0; t < SAMPLES; ++t) {
      double x = 0.04 * t + 0.3 * i;
      sensors[t * SENSORS + 0] = 2.0 + 1.5 * sin(x);
      sensors[t * SENSORS + 1] = 2.0 + 1.5 * cos(0.7 * x + i);
      sensors[t * SENSORS + 2] = 2.0 + sin(1.3 * x - i);
      motors[t * MOTORS + 0] = 0.4 * sin(x + 0.5);
      motors[t * MOTORS + 1] = 1.2 * cos(x - 0.2 * i);
    }
    if (btr_model_add_demo(model, sensors, motors, SAMPLES) != BTR_OK) return NULL;
  }
  return model;
}

static void observation(int worker, int t, double *obs) {
  double x = 0.04 * t + 0.1 * worker;
  obs[0] = 2.0 + 1.5 * sin(x);
  obs[1] = (t % 17 == 0) ? NAN : 2.0 + 1.5 * cos(0.7 * x + worker); /* a missing reading now and then */
  obs[2] = (t % 29 == 0) ? 1e300 : 2.0 + sin(1.3 * x - worker);     /* and an outlier */
}

struct worker {
  const btr_model *model;
  int id;
  int steps;
  double *commands; /* steps × MOTORS */
  int errors;
};

/* Makes its own replay from the shared model, steps it, queries it and the model,
 * and checks that its own failures are the ones btr_last_error() reports. */
static void *step_worker(void *arg) {
  struct worker *w = arg;
  btr_replay *replay = NULL;
  if (btr_replay_new(w->model, &replay) != BTR_OK) {
    ++w->errors;
    return NULL;
  }
  double obs[SENSORS], p[DEMOS];
  for (int t = 0; t < w->steps; ++t) {
    observation(w->id, t, obs);
    btr_status s = btr_replay_step(replay, obs, SENSORS, &w->commands[t * MOTORS], MOTORS);
    if (s < 0) ++w->errors;
    if (btr_replay_trajectory_probabilities(replay, p, DEMOS) != BTR_OK) ++w->errors;
    double sum = 0.0;
    for (int i = 0; i < DEMOS; ++i) sum += p[i];
    if (fabs(sum - 1.0) > 1e-12) ++w->errors;
    if (btr_model_sensor_count(w->model) != SENSORS) ++w->errors;
    if (t % 50 == 0) {
      /* A failure of this thread's own: an infinite reading on "front" (worker 0) or a
       * wrong size (worker 1); the message must be this thread's. */
      double bad[SENSORS] = {INFINITY, 1.0, 1.0};
      double command[MOTORS];
      if (w->id == 0) {
        if (btr_replay_step(replay, bad, SENSORS, command, MOTORS) != BTR_ERROR_INVALID_ARGUMENT) ++w->errors;
        if (strstr(btr_last_error(), "front") == NULL) ++w->errors;
      } else {
        if (btr_replay_step(replay, obs, SENSORS - 1, command, MOTORS) != BTR_ERROR_SIZE_MISMATCH) ++w->errors;
        if (strstr(btr_last_error(), "sensors") == NULL) ++w->errors;
      }
    }
  }
  size_t demo = 0, sample = 0;
  if (btr_replay_most_likely(replay, &demo, &sample) != BTR_OK || demo >= DEMOS) ++w->errors;
  btr_replay_free(replay);
  return NULL;
}

/* Const queries on the shared model and replays made and freed, meanwhile. */
static void *query_worker(void *arg) {
  struct worker *w = arg;
  double value = 0.0;
  for (int k = 0; k < w->steps; ++k) {
    if (btr_model_demo_count(w->model) != DEMOS) ++w->errors;
    if (btr_model_demo_length(w->model, (size_t)(k % DEMOS)) != SAMPLES) ++w->errors;
    if (strcmp(btr_model_sensor_name(w->model, 1), "left") != 0) ++w->errors;
    if (strcmp(btr_model_motor_name(w->model, 0), "linear") != 0) ++w->errors;
    if (btr_model_get_param(w->model, "theta_tau", &value) != BTR_OK || value != 0.3) ++w->errors;
    if (k % 20 == 0) {
      btr_replay *replay = NULL;
      if (btr_replay_new(w->model, &replay) != BTR_OK) ++w->errors;
      if (btr_replay_demo_count(replay) != DEMOS) ++w->errors;
      btr_replay_free(replay);
    }
  }
  return NULL;
}

/* Two stepping threads and two querying threads on one model; the commands must equal
 * those of the same replays stepped one after the other. */
static void run(double threads, int steps) {
  btr_model *model = make_model(threads);
  CHECK(model != NULL);
  if (model == NULL) return;
  struct worker w[4], alone[2];
  memset(w, 0, sizeof w);
  memset(alone, 0, sizeof alone);
  for (int i = 0; i < 4; ++i) {
    w[i].model = model;
    w[i].id = i % 2;
    w[i].steps = steps;
    w[i].commands = calloc((size_t)steps * MOTORS, sizeof(double));
  }
  pthread_t tid[4];
  for (int i = 0; i < 4; ++i) CHECK(pthread_create(&tid[i], NULL, i < 2 ? step_worker : query_worker, &w[i]) == 0);
  for (int i = 0; i < 4; ++i) CHECK(pthread_join(tid[i], NULL) == 0);
  for (int i = 0; i < 2; ++i) {
    alone[i] = w[i];
    alone[i].errors = 0;
    alone[i].commands = calloc((size_t)steps * MOTORS, sizeof(double));
    step_worker(&alone[i]);
    CHECK(memcmp(alone[i].commands, w[i].commands, (size_t)steps * MOTORS * sizeof(double)) == 0);
    CHECK(alone[i].errors == 0);
    free(alone[i].commands);
  }
  for (int i = 0; i < 4; ++i) {
    CHECK(w[i].errors == 0);
    free(w[i].commands);
  }
  btr_model_free(model);
}

/* Two threads stepping one replay at once: a data race the caller commits. */
static void *misuse_worker(void *arg) {
  struct worker *w = arg;
  btr_replay *replay = (btr_replay *)w->model; /* (the shared replay, passed through) */
  double obs[SENSORS], command[MOTORS];
  for (int t = 0; t < w->steps; ++t) {
    observation(w->id, t, obs);
    btr_replay_step(replay, obs, SENSORS, command, MOTORS);
  }
  return NULL;
}

static void misuse(int steps) {
  btr_model *model = make_model(1.0);
  btr_replay *replay = NULL;
  CHECK(model != NULL && btr_replay_new(model, &replay) == BTR_OK);
  if (replay == NULL) return;
  struct worker w[2];
  memset(w, 0, sizeof w);
  pthread_t tid[2];
  for (int i = 0; i < 2; ++i) {
    w[i].model = (const btr_model *)replay;
    w[i].id = i;
    w[i].steps = steps;
    CHECK(pthread_create(&tid[i], NULL, misuse_worker, &w[i]) == 0);
  }
  for (int i = 0; i < 2; ++i) CHECK(pthread_join(tid[i], NULL) == 0);
  btr_replay_free(replay);
  btr_model_free(model);
}

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s STEPS THREADS...\n", argv[0]);
    return 2;
  }
  int steps = atoi(argv[1]);
  if (strcmp(argv[2], "misuse") == 0) {
    misuse(steps);
  } else {
    for (int i = 2; i < argc; ++i) run(atof(argv[i]), steps);
  }
  printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
