// AlignedColumns: a matrix of doubles whose columns each start on a 64-byte
// boundary (a cache line), its rows padded with zeros to a multiple of 8.
// DifferentialEvolution keeps its population and trials in these, so that
// the trial kernel's loads of 8 doubles never straddle two cache lines
// (Eigen's own heap blocks are only 16-byte aligned in a baseline x86-64
// build, and a column of D = 63 doubles would start anywhere in a line).
// Copies are deep; a moved-from matrix may only be assigned to or destroyed.
//
//   AlignedColumns m(/*rows=*/63, /*cols=*/945);  // 64 × 945 doubles, zeros
//   m.matrix().col(3).setOnes();                  // a 63 × 945 Eigen view
//   const double* c = m.column(3);                // 64-byte aligned
#ifndef MOCAP_CORE_OPTIMISE_ALIGNED_COLUMNS_H_
#define MOCAP_CORE_OPTIMISE_ALIGNED_COLUMNS_H_

#include <algorithm>
#include <cstddef>
#include <memory>
#include <new>

#include "Eigen/Core"

namespace mocap::optimise {

class AlignedColumns final {
 public:
  using View = Eigen::Map<Eigen::MatrixXd, Eigen::Unaligned, Eigen::OuterStride<>>;
  using ConstView = Eigen::Map<const Eigen::MatrixXd, Eigen::Unaligned, Eigen::OuterStride<>>;

  AlignedColumns(int rows, int cols)
      : rows_(rows), stride_((rows + 7) & ~7), cols_(cols), data_(Allocate(Size())) {
    std::fill_n(data_.get(), Size(), 0.0);
  }
  AlignedColumns(const AlignedColumns& other) : AlignedColumns(other.rows_, other.cols_) {
    std::copy_n(other.data_.get(), Size(), data_.get());
  }
  AlignedColumns& operator=(const AlignedColumns& other) {
    if (this != &other) *this = AlignedColumns(other);
    return *this;
  }
  AlignedColumns(AlignedColumns&&) noexcept = default;
  AlignedColumns& operator=(AlignedColumns&&) noexcept = default;

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  int stride() const { return stride_; }  // doubles from one column to the next

  double* column(int c) { return data_.get() + static_cast<std::ptrdiff_t>(c) * stride_; }
  const double* column(int c) const {
    return data_.get() + static_cast<std::ptrdiff_t>(c) * stride_;
  }
  // rows × cols, without the padding.
  View matrix() { return View(data_.get(), rows_, cols_, Eigen::OuterStride<>(stride_)); }
  ConstView matrix() const {
    return ConstView(data_.get(), rows_, cols_, Eigen::OuterStride<>(stride_));
  }

 private:
  static constexpr std::align_val_t kAlignment{64};
  struct Free {
    void operator()(double* p) const { ::operator delete(p, kAlignment); }
  };

  std::size_t Size() const { return static_cast<std::size_t>(stride_) * cols_; }
  static std::unique_ptr<double, Free> Allocate(std::size_t count) {
    return std::unique_ptr<double, Free>(
        static_cast<double*>(::operator new(count * sizeof(double), kAlignment)));
  }

  int rows_;
  int stride_;
  int cols_;
  std::unique_ptr<double, Free> data_;
};

}  // namespace mocap::optimise

#endif  // MOCAP_CORE_OPTIMISE_ALIGNED_COLUMNS_H_
