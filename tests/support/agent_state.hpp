// An agent's trained state as bytes, for comparing runs bit for bit.
#pragma once

#include <sstream>
#include <string>

#include <hyperx/core/archive.hpp>

namespace hyperx::test {

/// Everything that training changes except wall time, as bytes: the policy, the belief model,
/// the bonus and the environments.
template <class A>
std::string state_bytes(A& agent) {
  std::ostringstream s;
  ArchiveWriter ar(s);
  ar("policy", agent.policy());
  ar("belief_model", agent.belief_model());
  ar("bonus", agent.bonus());
  ar("envs", agent.envs());
  return s.str();
}

}  // namespace hyperx::test
