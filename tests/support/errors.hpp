// What a test asks of an error: its message, and that the message says a given thing.
#pragma once

#include <functional>
#include <string>

#include <gtest/gtest.h>

#include <hyperx/core/error.hpp>

namespace hyperx::test {

/// The message of the hyperx::Error `f` throws ("no error" if none).
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace hyperx::test

#define EXPECT_CONTAINS(text, part)                          \
  EXPECT_NE(std::string(text).find(part), std::string::npos) \
      << "'" << (text) << "' does not contain '" << (part) << "'"
