#pragma once
/// The state of the link to a haptic device, as the device link tracks it (docs/protocol.md §4)
/// and the runtime reports it (angioforce/runtime/live.hpp).

#include <cstdint>

namespace af {

enum class LinkState : std::uint8_t {
  kVirtual = 0,    ///< built-in virtual device
  kHandshake = 1,  ///< waiting for the device's hello, or acknowledged and for its first sample
  kConnected = 2,  ///< motion samples arrive (the watchdog runs)
  kLinkLost = 3,   ///< watchdog tripped or device fault: force ramped to zero, a hello is needed
};

}  // namespace af
