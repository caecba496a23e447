#include <btr/btr.hpp>
#include <btr.h>

#include <iostream>

std::string version_from_a();

int main() {
  bool same = version_from_a() == btr::version() && version_from_a() == btr_version();
  std::cout << (same ? "1 passed, 0 failed" : "0 passed, 1 failed") << "\n";
  return same ? 0 : 1;
}
