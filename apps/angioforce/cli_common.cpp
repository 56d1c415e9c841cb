#include "commands.hpp"

namespace af::cli {
int& exit_code() {
  static int code = 0;  // process-wide by nature: the CLI has one exit code
  return code;
}
}  // namespace af::cli
