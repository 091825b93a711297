#pragma once
// A string-keyed table with a fixed capacity that forgets its least recently
// used entry when a new key arrives at capacity. For per-peer state (rate
// limits, repeat counts) that anyone who can reach a port can create: a new
// key or a new address per attempt must not grow the process without bound.
//
// Forgetting is the safe direction for the callers here: a forgotten peer
// starts again as new, so its next event is reported rather than hidden.
#include <cstddef>
#include <cstdint>
#include <list>
#include <string>
#include <unordered_map>
#include <utility>

namespace paonav {

template <typename V>
class BoundedTable {
 public:
  explicit BoundedTable(size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  // The entry of `key`, value-initialised when absent, now the most recently
  // used; *fresh says whether it was just created. At capacity a new key
  // first drops the least recently used entry, which onEvict(key, value)
  // sees before it goes.
  template <typename Evict>
  V& touch(const std::string& key, bool* fresh, Evict&& onEvict) {
    if (auto it = index_.find(key); it != index_.end()) {
      order_.splice(order_.begin(), order_, it->second);
      *fresh = false;
      return it->second->second;
    }
    if (index_.size() >= capacity_) {
      auto& oldest = order_.back();
      onEvict(oldest.first, oldest.second);
      index_.erase(oldest.first);
      order_.pop_back();
      ++evicted_;
    }
    order_.emplace_front(key, V{});
    index_.emplace(key, order_.begin());
    *fresh = true;
    return order_.front().second;
  }
  V& touch(const std::string& key, bool* fresh) {
    return touch(key, fresh, [](const std::string&, const V&) {});
  }

  // Every entry, most recently used first.
  template <typename F>
  void forEach(F f) const {
    for (const auto& [key, value] : order_) f(key, value);
  }

  size_t size() const { return index_.size(); }
  size_t capacity() const { return capacity_; }
  uint64_t evicted() const { return evicted_; }

 private:
  using Order = std::list<std::pair<std::string, V>>;
  size_t capacity_;
  Order order_;
  std::unordered_map<std::string, typename Order::iterator> index_;
  uint64_t evicted_ = 0;
};

}  // namespace paonav
