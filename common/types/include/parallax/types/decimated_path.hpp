#pragma once
/// A path of unbounded length kept in bounded memory: every `stride`-th point pushed is
/// kept; when `capacity` points are held, every other one is dropped and the stride doubles.
/// The points kept are always evenly spaced in push count (0, s, 2s, ...), the first push is
/// always kept, and the last push is reported separately (`last()`) so that a drawing ends
/// at the current position. Used for the paths of AgentStatus (the live viewer).
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <vector>

namespace parallax {

template <class Point>
class DecimatedPath {
 public:
  /// `capacity` ≥ 2: the most points held.
  explicit DecimatedPath(std::size_t capacity) : capacity_(capacity) {
    if (capacity < 2) throw std::invalid_argument("DecimatedPath: capacity must be at least 2");
    points_.reserve(capacity);
  }

  void push(const Point& p) {
    last_ = p;
    if (pushed_++ % stride_ != 0) return;
    if (points_.size() == capacity_) {
      std::size_t kept = 0;
      for (std::size_t i = 0; i < points_.size(); i += 2) points_[kept++] = points_[i];
      points_.resize(kept);
      stride_ *= 2;
      if ((pushed_ - 1) % stride_ != 0) return;
    }
    points_.push_back(p);
  }

  /// The kept points, oldest first, then the last point pushed if it is not the last kept one.
  std::vector<Point> points() const {
    std::vector<Point> out = points_;
    if (last_ && (pushed_ - 1) % stride_ != 0) out.push_back(*last_);
    return out;
  }
  std::size_t pushed() const { return pushed_; }
  std::size_t stride() const { return stride_; }
  std::size_t capacity() const { return capacity_; }

 private:
  std::size_t capacity_;
  std::size_t stride_ = 1;
  std::size_t pushed_ = 0;
  std::vector<Point> points_;
  std::optional<Point> last_;
};

}  // namespace parallax
