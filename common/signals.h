// StopOnSignals(&node): SIGINT and SIGTERM call node.Stop().  The services'
// Stop() only sets an atomic flag, so it is safe in a signal handler; their
// loops poll it.
#ifndef COMMON_SIGNALS_H_
#define COMMON_SIGNALS_H_

#include <csignal>

namespace tag {

template <typename Node>
void StopOnSignals(Node* node) {
  static Node* target = nullptr;
  target = node;
  auto handler = [](int) {
    if (target) target->Stop();
  };
  std::signal(SIGINT, handler);
  std::signal(SIGTERM, handler);
}

}  // namespace tag

#endif  // COMMON_SIGNALS_H_
