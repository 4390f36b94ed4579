#include "network_kernels.h"

#include <pcl_wgicp/core/nn_layers.h>

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#endif

#include <algorithm>
#include <type_traits>

namespace pcl_wgicp
{
namespace core
{
namespace kernels
{

namespace
{

// ---------------------------------------------------------------- products
//
// Every layer is C = A op(B) (+ bias), A with contiguous columns. In float and on
// CPUs with AVX-512 this runs a register-blocked kernel compiled for AVX-512 alone
// (the rest of the library keeps the baseline ISA that PCL's binaries use, so no
// Eigen type changes layout); elsewhere, and in double, it is Eigen's GEMM.

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define PCL_WGICP_HAVE_AVX512_KERNEL 1
#endif

#ifdef PCL_WGICP_HAVE_AVX512_KERNEL
bool
cpuHasAvx512()
{
  static const bool has = __builtin_cpu_supports("avx512f");
  return has;
}

/** The operands of C = A B' (+ bias): A column-major with leading dimension lda,
 * B'(p, j) = B[p * b_rs + j * b_cs], C column-major with leading dimension ldc; bias
 * may be null. */
struct Operands {
  const float* A;
  int lda;
  const float* B;
  int b_rs;
  int b_cs;
  const float* bias;
  float* C;
  int ldc;
};

/** C[:, j] = sum_p A[:, p] B(p, j) (+ bias) for an m-row tile of MV 16-float vectors
 * (the last one masked) and NR columns. Aligned to a cache line: its k loop is the
 * network's hot loop, whose speed otherwise moved with the code the linker put before
 * it (4 % between two builds of identical kernel code, docs/BENCHMARKS.md). */
template <int MV, int NR>
__attribute__((target("avx512f"), aligned(64))) inline void
tileAvx512(int k, const Operands& o, __mmask16 last)
{
  __m512 acc[NR][MV];
  _Pragma("GCC unroll 16") for (int v = 0; v < MV; ++v)
  {
    const __mmask16 mask = v + 1 == MV ? last : __mmask16(0xffff);
    const __m512 init
        = o.bias ? _mm512_maskz_loadu_ps(mask, o.bias + 16 * v) : _mm512_setzero_ps();
    _Pragma("GCC unroll 16") for (int j = 0; j < NR; ++j) acc[j][v] = init;
  }
  for (int p = 0; p < k; ++p) {
    __m512 a[MV];
    _Pragma("GCC unroll 16") for (int v = 0; v < MV; ++v) a[v]
        = v + 1 == MV ? _mm512_maskz_loadu_ps(last, o.A + p * o.lda + 16 * v)
                      : _mm512_loadu_ps(o.A + p * o.lda + 16 * v);
    _Pragma("GCC unroll 16") for (int j = 0; j < NR; ++j)
    {
      const __m512 b = _mm512_set1_ps(o.B[p * o.b_rs + j * o.b_cs]);
      _Pragma("GCC unroll 16") for (int v = 0; v < MV; ++v) acc[j][v]
          = _mm512_fmadd_ps(a[v], b, acc[j][v]);
    }
  }
  _Pragma("GCC unroll 16") for (int j = 0; j < NR; ++j)
      _Pragma("GCC unroll 16") for (int v = 0; v < MV; ++v)
  {
    float* c = o.C + j * o.ldc + 16 * v;
    if (v + 1 == MV)
      _mm512_mask_storeu_ps(c, last, acc[j][v]);
    else
      _mm512_storeu_ps(c, acc[j][v]);
  }
}

/** The n columns of one m-row panel, NR at a time. */
template <int MV>
__attribute__((target("avx512f"))) void
panelAvx512(int n, int k, Operands o, __mmask16 last)
{
  constexpr int NR = MV >= 3 ? 4 : 8;
  const float* B = o.B;
  float* C = o.C;
  int j = 0;
  for (; j + NR <= n; j += NR) {
    o.B = B + j * o.b_cs;
    o.C = C + j * o.ldc;
    tileAvx512<MV, NR>(k, o, last);
  }
  for (; j < n; ++j) {
    o.B = B + j * o.b_cs;
    o.C = C + j * o.ldc;
    tileAvx512<MV, 1>(k, o, last);
  }
}

/** C (m x n) = A (m x k) * B' (k x n) (+ bias), in panels of 64 rows. */
void
productAvx512(int m, int n, int k, const Operands& whole)
{
  for (int i = 0; i < m; i += 64) {
    const int rows = std::min(64, m - i);
    const int mv = (rows + 15) / 16;
    const int tail = rows - 16 * (mv - 1);
    const __mmask16 last
        = static_cast<__mmask16>(tail == 16 ? 0xffff : (1u << tail) - 1u);
    Operands o = whole;
    o.A = whole.A + i;
    o.bias = whole.bias ? whole.bias + i : nullptr;
    o.C = whole.C + i;
    switch (mv) {
    case 1:
      panelAvx512<1>(n, k, o, last);
      break;
    case 2:
      panelAvx512<2>(n, k, o, last);
      break;
    case 3:
      panelAvx512<3>(n, k, o, last);
      break;
    default:
      panelAvx512<4>(n, k, o, last);
      break;
    }
  }
}
#endif

#ifdef PCL_WGICP_HAVE_AVX512_KERNEL
/** d[i] *= (a[i] > 0 ? 1 : slope) over one contiguous column of n values. */
__attribute__((target("avx512f"))) void
leakyBackwardAvx512(const float* a, float* d, int n, float slope)
{
  const __m512 s = _mm512_set1_ps(slope);
  const __m512 zero = _mm512_setzero_ps();
  for (int i = 0; i < n; i += 16) {
    const __mmask16 m
        = static_cast<__mmask16>(n - i >= 16 ? 0xffff : (1u << (n - i)) - 1u);
    const __m512 av = _mm512_maskz_loadu_ps(m, a + i);
    const __m512 dv = _mm512_maskz_loadu_ps(m, d + i);
    const __mmask16 negative = _mm512_mask_cmp_ps_mask(m, av, zero, _CMP_LE_OQ);
    _mm512_mask_storeu_ps(d + i, m, _mm512_mask_mul_ps(dv, negative, dv, s));
  }
}
#endif

} // namespace

/** dA <- dA * LReLU'(.) from the layer output A (nn::leakyReluBackward, vectorised). */
template <typename Scalar>
void
leakyBackward(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& A,
              Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> dA,
              Scalar slope)
{
#ifdef PCL_WGICP_HAVE_AVX512_KERNEL
  if constexpr (std::is_same<Scalar, float>::value) {
    if (cpuHasAvx512()) {
      for (Eigen::Index j = 0; j < A.cols(); ++j)
        leakyBackwardAvx512(A.data() + j * A.outerStride(),
                            dA.data() + j * dA.outerStride(),
                            static_cast<int>(A.rows()),
                            slope);
      return;
    }
  }
#endif
  nn::leakyReluBackward<Scalar>(A, dA, slope);
}

/** C = A B + bias (transpose_b: C = A B^T + bias); bias may be null. */
template <typename Scalar>
void
product(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& A,
        const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& B,
        bool transpose_b,
        const Scalar* bias,
        Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> C)
{
#ifdef PCL_WGICP_HAVE_AVX512_KERNEL
  if constexpr (std::is_same<Scalar, float>::value) {
    if (cpuHasAvx512()) {
      const int ldb = static_cast<int>(B.outerStride());
      const Operands o{ A.data(),
                        static_cast<int>(A.outerStride()),
                        B.data(),
                        transpose_b ? ldb : 1,
                        transpose_b ? 1 : ldb,
                        bias,
                        C.data(),
                        static_cast<int>(C.outerStride()) };
      productAvx512(static_cast<int>(C.rows()),
                    static_cast<int>(C.cols()),
                    static_cast<int>(A.cols()),
                    o);
      return;
    }
  }
#endif
  if (transpose_b)
    C.noalias() = A * B.transpose();
  else
    C.noalias() = A * B;
  if (bias)
    C.colwise() += Eigen::Map<const Eigen::Matrix<Scalar, -1, 1>>(bias, C.rows());
}

template void product<float>(const Eigen::Ref<const Eigen::MatrixXf>&,
                             const Eigen::Ref<const Eigen::MatrixXf>&,
                             bool,
                             const float*,
                             Eigen::Ref<Eigen::MatrixXf>);
template void product<double>(const Eigen::Ref<const Eigen::MatrixXd>&,
                              const Eigen::Ref<const Eigen::MatrixXd>&,
                              bool,
                              const double*,
                              Eigen::Ref<Eigen::MatrixXd>);
template void leakyBackward<float>(const Eigen::Ref<const Eigen::MatrixXf>&,
                                   Eigen::Ref<Eigen::MatrixXf>,
                                   float);
template void leakyBackward<double>(const Eigen::Ref<const Eigen::MatrixXd>&,
                                    Eigen::Ref<Eigen::MatrixXd>,
                                    double);

} // namespace kernels
} // namespace core
} // namespace pcl_wgicp
