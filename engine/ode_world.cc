#include "engine/ode_world.h"

#include <cstdarg>
#include <cstdio>
#include <mutex>

#include <ode/ode.h>

namespace tessera {
namespace {

bool g_messages_fatal = false;

std::string Format(int num, const char* msg, va_list ap) {
  char buffer[1024];
  std::vsnprintf(buffer, sizeof(buffer), msg, ap);
  return "ODE (" + std::to_string(num) + "): " + buffer;
}

thread_local int g_quiet_depth = 0;

void ThrowingHandler(int num, const char* msg, va_list ap) {
  if (g_quiet_depth > 0) return;  // tearing down after a failed step
  throw OdeError(Format(num, msg, ap));
}

void MessageHandler(int num, const char* msg, va_list ap) {
  const std::string text = Format(num, msg, ap);
  if (g_messages_fatal) throw OdeError(text);
  std::fprintf(stderr, "tessera: %s\n", text.c_str());
}

}  // namespace

void EnsureOdeThreadData() {
  static std::once_flag once;
  std::call_once(once, [] {
    dInitODE2(0);
    dSetErrorHandler(ThrowingHandler);
    dSetDebugHandler(ThrowingHandler);
    dSetMessageHandler(MessageHandler);
  });
  thread_local bool allocated = false;
  if (!allocated) {
    if (!dAllocateODEDataForThread(dAllocateMaskAll)) {
      throw OdeError("ODE: dAllocateODEDataForThread failed");
    }
    allocated = true;
  }
}

void SetOdeMessagesFatalForTesting(bool fatal) { g_messages_fatal = fatal; }

ScopedOdeAssertionsIgnored::ScopedOdeAssertionsIgnored() { ++g_quiet_depth; }
ScopedOdeAssertionsIgnored::~ScopedOdeAssertionsIgnored() { --g_quiet_depth; }

}  // namespace tessera
