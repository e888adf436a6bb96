// Callbacks in the ensmallen style: any object with any subset of the hooks
//   on_begin(agent)                     before the first iteration
//   on_iteration(agent, stats)          after every iteration; returning true stops training
//   on_evaluation(agent, report)        after every evaluation (before that iteration's hook)
//   on_end(agent)                       after the last iteration
// is a callback. The dispatchers below call a hook only if the object has it.
#pragma once

#include <type_traits>

#include "hyperx/train/report.hpp"

namespace hyperx::train::callback {

template <class C, class A>
void begin(C& c, A& agent) {
  if constexpr (requires { c.on_begin(agent); }) c.on_begin(agent);
}

template <class C, class A>
void evaluation(C& c, A& agent, const EvalReport& report) {
  if constexpr (requires { c.on_evaluation(agent, report); }) c.on_evaluation(agent, report);
}

/// True if the callback asks to stop.
template <class C, class A>
bool iteration(C& c, A& agent, const IterationStats& stats) {
  if constexpr (requires { c.on_iteration(agent, stats); }) {
    if constexpr (std::is_convertible_v<decltype(c.on_iteration(agent, stats)), bool>)
      return bool(c.on_iteration(agent, stats));
    else
      c.on_iteration(agent, stats);
  }
  return false;
}

template <class C, class A>
void end(C& c, A& agent) {
  if constexpr (requires { c.on_end(agent); }) c.on_end(agent);
}

}  // namespace hyperx::train::callback
