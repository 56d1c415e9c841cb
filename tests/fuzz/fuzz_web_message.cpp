// libFuzzer target: the training view's WebSocket message decoder, as a hostile page would
// send. Its contract: nullopt with a one-line error, or a valid message; never an exception.
#include <string_view>

#include "angioforce/web/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<std::string> scenarios = {"straight", "bend", "aortic-arch"};
  std::string error;
  const auto msg = af::web::decode_client_message(
      std::string_view(reinterpret_cast<const char*>(data), size), scenarios, error);
  if (!msg && error.empty()) __builtin_trap();  // a refusal always says why
  return 0;
}
