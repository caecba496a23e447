/* 01_c_minimal: load a demo set, replay an observation log, print the commands.
 *
 *   c_minimal DEMOS.json OBS.csv
 *
 * OBS.csv has a header naming the sensor channels (in the model's order) and one row
 * per step; an empty field is a missing reading. */
#include <btr.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_LINE 4096
#define MAX_VALUES 256

/* Splits one CSV line into numbers; an empty field becomes NaN (a missing reading). */
static size_t parse_row(char *line, double *values, size_t max) {
  size_t count = 0;
  char *field = line;
  for (;;) {
    char *end = strchr(field, ',');
    if (end != NULL) *end = '\0';
    field[strcspn(field, "\r\n")] = '\0';
    if (count < max) values[count] = field[0] == '\0' ? NAN : strtod(field, NULL);
    ++count;
    if (end == NULL) break;
    field = end + 1;
  }
  return count;
}

static const char usage[] =
    "usage: %s DEMOS.json OBS.csv\n"
    "Replays the observation log OBS.csv (a header naming the sensor channels, one row per\n"
    "step, an empty field for a missing reading) on the demo set DEMOS.json and prints the\n"
    "command of every step.\n";

int main(int argc, char **argv) {
  if (argc == 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0)) {
    printf(usage, argv[0]);
    return 0;
  }
  if (argc != 3) {
    fprintf(stderr, usage, argv[0]);
    return 2;
  }
  btr_model *model = NULL;
  if (btr_model_from_file(argv[1], &model) != BTR_OK) {
    fprintf(stderr, "cannot load %s: %s\n", argv[1], btr_last_error());
    return 1;
  }
  btr_replay *replay = NULL;
  btr_status status = btr_replay_new(model, &replay);
  size_t sensors = btr_model_sensor_count(model);
  size_t motors = btr_model_motor_count(model);
  btr_model_free(model); /* the replay keeps what it needs */
  if (status != BTR_OK) {
    fprintf(stderr, "cannot replay %s: %s\n", argv[1], btr_last_error());
    return 1;
  }
  FILE *log = fopen(argv[2], "r");
  if (log == NULL) {
    fprintf(stderr, "cannot open %s\n", argv[2]);
    btr_replay_free(replay);
    return 1;
  }
  char line[MAX_LINE];
  double observation[MAX_VALUES], command[MAX_VALUES];
  int step = 0, code = 0;
  if (fgets(line, sizeof line, log) == NULL) line[0] = '\0'; /* header */
  while (fgets(line, sizeof line, log) != NULL) {
    if (parse_row(line, observation, MAX_VALUES) != sensors || motors > MAX_VALUES) {
      fprintf(stderr, "%s: row %d does not have %zu values\n", argv[2], step + 2, sensors);
      code = 1;
      break;
    }
    status = btr_replay_step(replay, observation, sensors, command, motors);
    if (status < 0) {
      fprintf(stderr, "step %d: %s: %s\n", step, btr_status_string(status), btr_last_error());
      code = 1;
      break;
    }
    printf("step %d:", step);
    for (size_t m = 0; m < motors; ++m) printf(" %.6f", command[m]);
    printf("%s\n", status == BTR_FINISHED ? "  (finished)" : "");
    ++step;
  }
  fclose(log);
  btr_replay_free(replay);
  return code;
}
