// btr::Replay::try_step allocates nothing, whether the step succeeds or fails
// (the C call allocates nothing either way; a failing step() throws, and its
// exception and message are allocations). The program's own malloc family
// counts every heap allocation of the process (C++ operator new, the
// exception runtime and the Rust library all end in malloc) and forwards to
// the next definition, libc's or valgrind's. Positive controls show that the
// counter sees allocations (under valgrind, only with
// --soname-synonyms=somalloc=nouserintercepts, which leaves this program's
// allocator in place).
// Usage: try_step_alloc CASE.json   (a golden case with two motors or more, e.g. case-2.json)
#include <btr/btr.hpp>
#include <dlfcn.h>

#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <new>
#include <string>
#include <vector>

#include "btr_check.hpp"

using btr_check::expect;

// ---- counting allocation -------------------------------------------------------

namespace {

std::atomic<bool> counting{false};
std::atomic<long> allocations{0};

using Malloc = void *(*)(std::size_t);
using Calloc = void *(*)(std::size_t, std::size_t);
using Realloc = void *(*)(void *, std::size_t);
using Free = void (*)(void *);
using Memalign = void *(*)(std::size_t, std::size_t);
using PosixMemalign = int (*)(void **, std::size_t, std::size_t);

Malloc next_malloc = nullptr;
Calloc next_calloc = nullptr;
Realloc next_realloc = nullptr;
Free next_free = nullptr;
Memalign next_aligned_alloc = nullptr;
Memalign next_memalign = nullptr;
PosixMemalign next_posix_memalign = nullptr;

// dlsym may allocate while the next definitions are looked up: those few
// blocks come from here and are never freed.
alignas(std::max_align_t) char bootstrap[16384];
std::size_t bootstrap_used = 0;
bool resolving = false;

void *bootstrap_alloc(std::size_t size) {
  const std::size_t align = alignof(std::max_align_t);
  const std::size_t start = (bootstrap_used + align - 1) / align * align;
  if (start + size > sizeof bootstrap) return nullptr;
  bootstrap_used = start + size;
  return bootstrap + start;
}

bool from_bootstrap(const void *p) {
  return p >= static_cast<const void *>(bootstrap) && p < static_cast<const void *>(bootstrap + sizeof bootstrap);
}

template <class F>
F next(const char *name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

void resolve() {
  resolving = true;
  next_malloc = next<Malloc>("malloc");
  next_calloc = next<Calloc>("calloc");
  next_realloc = next<Realloc>("realloc");
  next_free = next<Free>("free");
  next_aligned_alloc = next<Memalign>("aligned_alloc");
  next_memalign = next<Memalign>("memalign");
  next_posix_memalign = next<PosixMemalign>("posix_memalign");
  resolving = false;
}

void count() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

extern "C" {

void *malloc(std::size_t size) {
  if (next_malloc == nullptr) {
    if (resolving) return bootstrap_alloc(size);
    resolve();
  }
  count();
  return next_malloc(size);
}

void *calloc(std::size_t n, std::size_t size) {
  if (next_calloc == nullptr) {
    if (resolving) return bootstrap_alloc(n * size);  // bootstrap is zero (static storage)
    resolve();
  }
  count();
  return next_calloc(n, size);
}

void *realloc(void *p, std::size_t size) {
  if (next_realloc == nullptr) resolve();
  count();
  return next_realloc(p, size);
}

void free(void *p) {
  if (p == nullptr || from_bootstrap(p)) return;
  if (next_free == nullptr) resolve();
  next_free(p);
}

void *aligned_alloc(std::size_t align, std::size_t size) {
  if (next_aligned_alloc == nullptr) resolve();
  count();
  return next_aligned_alloc(align, size);
}

void *memalign(std::size_t align, std::size_t size) {
  if (next_memalign == nullptr) resolve();
  count();
  return next_memalign(align, size);
}

int posix_memalign(void **out, std::size_t align, std::size_t size) {
  if (next_posix_memalign == nullptr) resolve();
  count();
  return next_posix_memalign(out, align, size);
}

}  // extern "C"

// operator new and delete on the counted malloc and free (valgrind would otherwise
// give libstdc++'s its own allocator; run it with --soname-synonyms=somalloc=nouserintercepts).
void *operator new(std::size_t size) {
  if (void *p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void *operator new[](std::size_t size) { return operator new(size); }
void *operator new(std::size_t size, const std::nothrow_t &) noexcept { return std::malloc(size == 0 ? 1 : size); }
void *operator new[](std::size_t size, const std::nothrow_t &) noexcept { return std::malloc(size == 0 ? 1 : size); }
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }

namespace {

template <class F>
long allocations_during(F f) {
  allocations = 0;
  counting = true;
  f();
  counting = false;
  return allocations.load();
}

// ---- the checks ------------------------------------------------------------------

void check(const char *path) {
  btr::Model model = btr::Model::from_file(path);
  btr::Replay replay(model);
  const std::size_t ns = replay.sensor_count(), nm = replay.motor_count();
  if (!expect(nm >= 2, std::string(path) + " has fewer than 2 motors")) return;
  std::vector<double> command(nm, 0.0), good(ns, 0.5), missing(ns, NAN);
  const double inf = std::numeric_limits<double>::infinity();

  // Positive controls: the counter sees allocations, and a failing step() allocates.
  expect(allocations_during([] { std::string s(100, 'x'); }) >= 1, "the counter sees a std::string's allocation");
  long thrown = allocations_during([&] {
    std::vector<double> bad = good;
    bad[0] = inf;
    try {
      replay.step(bad, command);
    } catch (const btr::Error &) {
    }
  });
  expect(thrown >= 2, "a failing step() allocates (its exception and message): " + std::to_string(thrown));

  // Failures of every kind through try_step, repeated (the message is rewritten in
  // place), each allocating nothing and leaving the state and the command alone.
  std::vector<double> plus_inf = good, minus_inf = good, short_obs(ns - 1, 0.5), long_obs(ns + 1, 0.5);
  plus_inf[0] = inf;
  minus_inf[ns - 1] = -inf;
  std::vector<double> short_command(nm - 1), long_command(nm + 1);  // the case has 2 motors or more
  struct Case {
    const char *what;
    const std::vector<double> *observation;
    std::vector<double> *out;
    btr_status want;
  };
  const Case cases[] = {{"+inf reading", &plus_inf, &command, BTR_ERROR_INVALID_ARGUMENT},
                        {"-inf reading", &minus_inf, &command, BTR_ERROR_INVALID_ARGUMENT},
                        {"one reading too few", &short_obs, &command, BTR_ERROR_SIZE_MISMATCH},
                        {"one reading too many", &long_obs, &command, BTR_ERROR_SIZE_MISMATCH},
                        {"command one too short", &good, &short_command, BTR_ERROR_SIZE_MISMATCH},
                        {"command one too long", &good, &long_command, BTR_ERROR_SIZE_MISMATCH}};
  replay.try_step(good, command);
  for (const Case &c : cases) {
    for (int round = 0; round < 3; ++round) {
      const std::uint64_t steps = replay.step_count();
      const std::vector<double> before = *c.out;
      btr_status status = BTR_OK;
      const long n = allocations_during([&] { status = replay.try_step(*c.observation, *c.out); });
      const std::string where = std::string(c.what) + ", round " + std::to_string(round);
      expect(status == c.want, where + ": status " + std::to_string(status));
      expect(n == 0, where + ": " + std::to_string(n) + " allocations");
      expect(replay.step_count() == steps && *c.out == before, where + ": state and command unchanged");
      expect(std::string(btr_last_error()).find("btr_replay_step") == 0, where + ": " + btr_last_error());
    }
  }
  // A moved-from replay: a status, not a crash or an exception.
  btr::Replay moved = std::move(replay);
  btr_status status = BTR_OK;
  const long n = allocations_during([&] { status = replay.try_step(good, command); });
  expect(status == BTR_ERROR_NULL_ARGUMENT && n == 0, "a moved-from replay: null argument, no allocation");

  // Successful steps, missing readings among them, allocate nothing either.
  long ok = 0;
  const long during = allocations_during([&] {
    for (int t = 0; t < 200; ++t) {
      std::vector<double> &obs = t % 5 == 0 ? missing : good;
      obs[static_cast<std::size_t>(t) % ns] = t % 5 == 0 ? NAN : 0.01 * t;
      ok += moved.try_step(obs, command) >= 0;
    }
  });
  expect(ok == 200, "200 steps succeed through try_step: " + std::to_string(ok));
  expect(during == 0, "200 steps through try_step: " + std::to_string(during) + " allocations");
}

}  // namespace

int main(int argc, char **argv) {
  if (auto status = btr_check::usage(argc, argv, "CASE.json",
                                     "Checks that btr::Replay::try_step allocates nothing, failing or not.", 1)) {
    return *status;
  }
  try {
    check(argv[1]);
  } catch (const std::exception &e) {
    expect(false, std::string("unexpected exception: ") + e.what());
  }
  return btr_check::finish();
}
