/* btr_check.h - the checks of the C test programs: each CHECK counts a pass or prints
 * where it failed; CHECK_STATUS also prints the status's name and btr_last_error(). A
 * program ends with `return failed == 0 ? 0 : 1` after printing the counts. */
#ifndef BTR_CHECK_H
#define BTR_CHECK_H

#include <btr.h>
#include <stdio.h>

static int passed = 0;
static int failed = 0;

#define CHECK(cond)                                                            \
  do {                                                                         \
    if (cond) {                                                                \
      ++passed;                                                                \
    } else {                                                                   \
      ++failed;                                                                \
      fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
    }                                                                          \
  } while (0)

#define CHECK_STATUS(call, want)                                                              \
  do {                                                                                        \
    btr_status got_ = (call);                                                                 \
    if (got_ == (want)) {                                                                     \
      ++passed;                                                                               \
    } else {                                                                                  \
      ++failed;                                                                               \
      fprintf(stderr, "%s:%d: %s returned %d (%s), want %d; last error: %s\n", __FILE__,     \
              __LINE__, #call, got_, btr_status_string(got_), (int)(want), btr_last_error()); \
    }                                                                                         \
  } while (0)

#endif
