// Compiled at configure time with the libraries' code-generation flags (cmake/WarmstartAbi.cmake):
// the strings below, read back from the binary, say what Eigen's alignment, vector width and
// instruction sets are under those flags. warmstart/config.h records them for the ABI guard.
#include <Eigen/Core>

#define WARMSTART_PROBE_STRING_(x) #x
#define WARMSTART_PROBE_STRING(x) WARMSTART_PROBE_STRING_(x)

namespace {
constexpr int kDoublePacketSize = Eigen::internal::packet_traits<double>::size;
static_assert(kDoublePacketSize > 0 && kDoublePacketSize < 10, "kPacketSize holds one digit");
}  // namespace

const char kAlignment[] = "warmstart_abi_align=" WARMSTART_PROBE_STRING(EIGEN_MAX_ALIGN_BYTES);
const char kPacketSize[] = {'w', 'a', 'r', 'm', 's', 't', 'a', 'r', 't', '_', 'a', 'b', 'i', '_',
                            'p', 'a', 'c', 'k', 'e', 't', '=', char('0' + kDoublePacketSize), '\0'};
const char kInstructionSets[] = "warmstart_abi_isa="
#if defined(EIGEN_VECTORIZE_AVX512)
    " AVX512F"
#endif
#if defined(EIGEN_VECTORIZE_AVX512DQ)
    " AVX512DQ"
#endif
#if defined(EIGEN_VECTORIZE_AVX2)
    " AVX2"
#endif
#if defined(EIGEN_VECTORIZE_AVX)
    " AVX"
#endif
#if defined(EIGEN_VECTORIZE_FMA)
    " FMA"
#endif
#if defined(EIGEN_VECTORIZE_SSE4_2)
    " SSE4.2"
#endif
#if defined(EIGEN_VECTORIZE_SSE2)
    " SSE2"
#endif
#if defined(EIGEN_VECTORIZE_NEON)
    " NEON"
#endif
#if !defined(EIGEN_VECTORIZE)
    " none"
#endif
    ;

int main(int argc, char**) {
  // Reading each string keeps it in the binary.
  return kAlignment[argc] + kPacketSize[argc] + kInstructionSets[argc];
}
