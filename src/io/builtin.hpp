#pragma once
// The built-in scenario files, compiled in from scenarios/*.json by embed_scenarios.cmake.
#include <cstddef>
#include <string_view>

namespace af::io_detail {

struct BuiltinScenarioText {
  const char* name;  ///< file stem, e.g. "bend"
  const char* text;  ///< the JSON text, NUL-terminated
  std::size_t size;  ///< bytes of text without the NUL
};

extern const BuiltinScenarioText kBuiltinScenarioTexts[];
extern const std::size_t kNumBuiltinScenarioTexts;

}  // namespace af::io_detail
