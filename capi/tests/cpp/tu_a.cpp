// Two translation units including both headers link into one program.
#include <btr.h>
#include <btr/btr.hpp>

std::string version_from_a() { return btr::version(); }
