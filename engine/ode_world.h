#pragma once
// Process-wide ODE set-up. ODE is initialised once (dInitODE2) and every
// thread that steps a world must call EnsureOdeThreadData() first (it calls
// dAllocateODEDataForThread once per thread). ODE's error and debug handlers
// throw OdeError; its message handler logs to stderr, or throws too when
// SetOdeMessagesFatalForTesting(true) (tests: any ODE message is a failure).
#include <stdexcept>
#include <string>

namespace tessera {

class OdeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Initialises ODE for this process (idempotent, thread-safe) and allocates
// ODE's per-thread data for the calling thread (idempotent per thread).
void EnsureOdeThreadData();

void SetOdeMessagesFatalForTesting(bool fatal);

// While one exists, ODE's error and debug handlers return instead of
// throwing on this thread: for destroying a world whose step threw (ODE
// asserts then that its threading job list is empty, and a destructor must
// not throw).
class ScopedOdeAssertionsIgnored {
 public:
  ScopedOdeAssertionsIgnored();
  ~ScopedOdeAssertionsIgnored();
  ScopedOdeAssertionsIgnored(const ScopedOdeAssertionsIgnored&) = delete;
  ScopedOdeAssertionsIgnored& operator=(const ScopedOdeAssertionsIgnored&) = delete;
};

}  // namespace tessera
