// The always-on check of the gnn library for programming errors (a broken precondition of a call,
// never bad input: input is reported through a bool and a message). It prints file, line, the
// condition and a message and aborts, in every build type.
#ifndef GNN_INTERNAL_CHECK_H_
#define GNN_INTERNAL_CHECK_H_

#include <cstdio>
#include <cstdlib>
#include <string>

namespace gnn::internal {

[[noreturn]] inline void CheckFailed(const char* file, int line, const char* condition,
                                     const std::string& message) {
  std::fprintf(stderr, "%s:%d: check failed: %s (%s)\n", file, line, condition, message.c_str());
  std::abort();
}

}  // namespace gnn::internal

/// Aborts with file, line and `message` (evaluated only on failure) unless `condition` holds.
#define GNN_CHECK(condition, message)                                       \
  do {                                                                      \
    if (!(condition)) {                                                     \
      ::gnn::internal::CheckFailed(__FILE__, __LINE__, #condition, message); \
    }                                                                       \
  } while (false)

#endif  // GNN_INTERNAL_CHECK_H_
