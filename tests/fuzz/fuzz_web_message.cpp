// libFuzzer target: the training view's WebSocket message decoder, as a hostile page would
// send. Its contract: nullopt with a one-line error, or a valid message; never an exception.
#include <cmath>
#include <string_view>

#include "angioforce/web/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<std::string> scenarios = {"straight", "bend", "aortic-arch"};
  std::string error;
  const auto msg = af::web::decode_client_message(
      std::string_view(reinterpret_cast<const char*>(data), size), scenarios, error);
  if (!msg && error.empty()) __builtin_trap();                          // a refusal says why
  if (!msg && error.find('\n') != std::string::npos) __builtin_trap();  // in one line
  // an accepted imaging report holds only finite, non-negative, bounded numbers
  if (msg && msg->command.type == af::UiCommand::Type::kImaging) {
    const af::ImagingMetrics& x = msg->command.imaging;
    for (double v : {x.fluoro_time, x.cine_time, x.dap_proxy, x.air_kerma_proxy, x.contrast_volume})
      if (!std::isfinite(v) || v < 0.0 || v > 1e12) __builtin_trap();
    for (std::uint64_t n : {x.fluoro_pulses, x.cine_runs, x.cine_frames, x.contrast_injections})
      if (n > 1'000'000'000u) __builtin_trap();
  }
  return 0;
}
