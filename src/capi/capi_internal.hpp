#pragma once
// Shared pieces of the C ABI's implementation: the handle tables, the thread-local last error
// and the guard that turns every exception into a status code (include/angioforce/angioforce.h).
#include <cstdint>
#include <memory>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "angioforce/angioforce.h"
#include "angioforce/io/scenario.hpp"

namespace af::capi {

/// Sets the calling thread's last error and returns `status`.
int fail(int status, const std::string& message) noexcept;

/// Runs `f(where)` (returns a status); every exception becomes a status and a message: InputError
/// and std::invalid_argument -> AF_ERR_INPUT, std::bad_alloc -> AF_ERR_INTERNAL, others
/// AF_ERR_INTERNAL with their message, prefixed with `where` (the function's name).
template <class F>
int guard(const char* where, F&& f) noexcept {
  try {
    return f(where);
  } catch (const InputError& e) {
    return fail(AF_ERR_INPUT, e.what());
  } catch (const std::invalid_argument& e) {
    return fail(AF_ERR_INPUT, e.what());
  } catch (const std::bad_alloc&) {
    return fail(AF_ERR_INTERNAL, std::string(where) + ": out of memory");
  } catch (const std::exception& e) {
    return fail(AF_ERR_INTERNAL, std::string(where) + ": " + e.what());
  } catch (...) {
    return fail(AF_ERR_INTERNAL, std::string(where) + ": unknown exception");
  }
}

/// Checks a required pointer argument.
#define AF_CHECK_PTR(p) \
  if (!(p)) return ::af::capi::fail(AF_ERR_NULL, std::string(fn) + ": " #p " is NULL")

/// Handles are the slot index + 1 in the low kIndexBits bits and the slot's generation above;
/// a destroyed slot's generation moves on, so stale handles never match. The table owns the
/// objects through shared_ptr: a call in flight keeps its object alive while another thread
/// destroys the handle. Lookups take a mutex that only API callers share (never the haptic
/// thread).
template <class T>
class HandleTable {
 public:
  static constexpr unsigned kIndexBits = sizeof(std::uintptr_t) == 8 ? 24 : 12;
  static constexpr std::uintptr_t kIndexMask = (std::uintptr_t{1} << kIndexBits) - 1;
  static constexpr std::uintptr_t kGenerationMax =
      (~std::uintptr_t{0}) >> kIndexBits;  // generation wraps within this

  /// 0 when the table is full.
  std::uintptr_t add(std::shared_ptr<T> obj) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::size_t i;
    if (!free_.empty()) {
      i = free_.back();
      free_.pop_back();
    } else {
      if (slots_.size() >= kIndexMask) return 0;
      slots_.emplace_back();
      i = slots_.size() - 1;
    }
    Slot& s = slots_[i];
    s.obj = std::move(obj);
    return (s.generation << kIndexBits) | static_cast<std::uintptr_t>(i + 1);
  }
  /// Empty when the handle is 0, stale or unknown.
  std::shared_ptr<T> get(std::uintptr_t h) const {
    std::lock_guard<std::mutex> lock(mutex_);
    Slot const* s = find(h);
    return s ? s->obj : nullptr;
  }
  /// Takes the object out; empty when the handle is stale or unknown.
  std::shared_ptr<T> remove(std::uintptr_t h) {
    std::lock_guard<std::mutex> lock(mutex_);
    Slot* s = const_cast<Slot*>(find(h));
    if (!s) return nullptr;
    std::shared_ptr<T> out = std::move(s->obj);
    s->obj.reset();
    s->generation = s->generation >= kGenerationMax ? 1 : s->generation + 1;
    free_.push_back((h & kIndexMask) - 1);
    return out;
  }

 private:
  struct Slot {
    std::shared_ptr<T> obj;
    std::uintptr_t generation = 1;
  };
  const Slot* find(std::uintptr_t h) const noexcept {
    const std::uintptr_t idx = h & kIndexMask;
    if (idx == 0 || idx > slots_.size()) return nullptr;
    const Slot& s = slots_[idx - 1];
    if (!s.obj || s.generation != (h >> kIndexBits)) return nullptr;
    return &s;
  }
  mutable std::mutex mutex_;
  std::vector<Slot> slots_;
  std::vector<std::size_t> free_;
};

}  // namespace af::capi
