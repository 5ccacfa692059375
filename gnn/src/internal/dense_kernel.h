// The fused float kernel of inference: y = activation(init + W x) for a few columns at a time,
// with W's columns kept in SIMD registers' worth of rows and x read in place (no packing), the
// initial value (a bias, or the gathered sender and receiver projections of an edge) loaded into
// the accumulators and the result handed to an epilogue (activation, store, residual, scatter)
// while it is still in registers. It replaces Eigen's GEMM plus the separate bias, activation,
// gather and scatter passes of the first implementation (docs/gnn.md, "Benchmark").
#ifndef GNN_INTERNAL_DENSE_KERNEL_H_
#define GNN_INTERNAL_DENSE_KERNEL_H_

#include <Eigen/Core>
#include <algorithm>
#include <vector>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "gnn/activation.h"

namespace gnn::internal {

// Eigen's widest float packet for the build's flags (16 floats with AVX-512).
using Packet = Eigen::internal::packet_traits<float>::type;
inline constexpr int kLanes = Eigen::internal::packet_traits<float>::size;

// Columns per tile of the tiled MLPs: a tile's intermediates (width x kTileColumns floats, 12 KB
// at width 32) stay in L1 from one layer to the next. A multiple of every register block's column
// count (12, 8, 6).
inline constexpr int kTileColumns = 96;

/// One linear layer in the kernel's layout: the out x in weight with its rows padded with zeros to
/// a multiple of kLanes (column k is the kLanes-aligned run of weights that multiply input k), and
/// the bias padded the same way.
struct PackedLayer {
  Eigen::MatrixXf weight;  // padded_rows x num_inputs
  Eigen::VectorXf bias;    // padded_rows
  int num_outputs = 0;
  int num_inputs = 0;
  int num_vectors() const { return static_cast<int>(weight.rows()) / kLanes; }
};

/// Pads `weight` (out x in) and `bias` (out) into the kernel's layout.
inline PackedLayer PackLayer(const Eigen::MatrixXf& weight, const Eigen::VectorXf& bias) {
  PackedLayer layer;
  layer.num_outputs = static_cast<int>(weight.rows());
  layer.num_inputs = static_cast<int>(weight.cols());
  const Eigen::Index padded = (weight.rows() + kLanes - 1) / kLanes * kLanes;
  layer.weight = Eigen::MatrixXf::Zero(padded, weight.cols());
  layer.weight.topRows(weight.rows()) = weight;
  layer.bias = Eigen::VectorXf::Zero(padded);
  layer.bias.head(bias.size()) = bias;
  return layer;
}

// Rows of row-vector r of a layer of `num_rows` rows (kLanes except for a last, partial one).
inline int VectorRows(int num_rows, int r) { return std::min(kLanes, num_rows - r * kLanes); }

// Loads / stores the `count` (<= kLanes) floats at `data`; the lanes beyond count load as zero and
// are never stored, so a partial vector never touches the next column. No function calls (a call
// would make the compiler keep the accumulators of RegisterBlock in memory): masked moves with
// AVX-512, a lane loop otherwise.
inline Packet LoadRows(const float* data, int count) {
  if (count == kLanes) return Eigen::internal::ploadu<Packet>(data);
#if defined(__AVX512F__)
  return _mm512_maskz_loadu_ps(static_cast<__mmask16>((1u << count) - 1u), data);
#else
  alignas(64) float values[kLanes] = {};
  for (int i = 0; i < count; ++i) values[i] = data[i];
  return Eigen::internal::pload<Packet>(values);
#endif
}
inline void StoreRows(float* data, int count, Packet value) {
  if (count == kLanes) {
    Eigen::internal::pstoreu(data, value);
    return;
  }
#if defined(__AVX512F__)
  _mm512_mask_storeu_ps(data, static_cast<__mmask16>((1u << count) - 1u), value);
#else
  alignas(64) float values[kLanes];
  Eigen::internal::pstore(values, value);
  for (int i = 0; i < count; ++i) data[i] = values[i];
#endif
}

// Activations the kernel applies in registers (the others run over a stored tile, through
// Eigen's vectorised expressions: see RunMlpTile).
inline bool InRegisters(Activation activation) {
  return activation == Activation::kIdentity || activation == Activation::kRelu;
}
inline Packet Activate(Activation activation, Packet value) {
  return activation == Activation::kRelu
             ? Eigen::internal::pmax(value, Eigen::internal::pset1<Packet>(0.0f))
             : value;
}

// GNN_UNROLL unrolls the fixed-count loops over accumulators completely, so that every acc[r][j]
// has a constant index and lives in a register (without it GCC kept the array on the stack and
// stored it on every step of the k loop: 58 instead of about 150 GFLOP/s measured).
#define GNN_UNROLL _Pragma("GCC unroll 32")

template <int R, int J, typename Init, typename Epilogue>
inline void RegisterBlock(const PackedLayer& layer, const float* x, Eigen::Index x_stride, int r0,
                          int c0, Init& init, Epilogue& epilogue) {
  Packet acc[R][J];
  GNN_UNROLL for (int j = 0; j < J; ++j) {
    GNN_UNROLL for (int r = 0; r < R; ++r) acc[r][j] = init(c0 + j, r0 + r);
  }
  const float* w = layer.weight.data() + r0 * kLanes;
  const Eigen::Index w_stride = layer.weight.rows();
  const float* column = x + c0 * x_stride;
  const int num_inputs = layer.num_inputs;
  for (int k = 0; k < num_inputs; ++k) {
    Packet weights[R];
    GNN_UNROLL for (int r = 0; r < R; ++r) {
      weights[r] = Eigen::internal::ploadu<Packet>(w + k * w_stride + r * kLanes);
    }
    GNN_UNROLL for (int j = 0; j < J; ++j) {
      const Packet input = Eigen::internal::pset1<Packet>(column[j * x_stride + k]);
      GNN_UNROLL for (int r = 0; r < R; ++r) {
        acc[r][j] = Eigen::internal::pmadd(weights[r], input, acc[r][j]);
      }
    }
  }
  GNN_UNROLL for (int j = 0; j < J; ++j) {
    GNN_UNROLL for (int r = 0; r < R; ++r) epilogue(c0 + j, r0 + r, acc[r][j]);
  }
}

// Accumulators per register block: 24 of the 32 vector registers of AVX-512, 12 of the 16 of
// AVX or SSE (the rest hold weights and broadcasts).
inline constexpr int kNumAccumulators = kLanes == 16 ? 24 : 12;

// All columns [0, num_columns) for R row-vectors from r0: blocks of J columns, then 4, 2, 1 for
// the rest.
template <int R, typename Init, typename Epilogue>
inline void RowPanel(const PackedLayer& layer, const float* x, Eigen::Index x_stride,
                     int num_columns, int r0, Init& init, Epilogue& epilogue) {
  constexpr int J = std::max(1, std::min(12, kNumAccumulators / R));
  int c = 0;
  for (; c + J <= num_columns; c += J) {
    RegisterBlock<R, J>(layer, x, x_stride, r0, c, init, epilogue);
  }
  for (; c + 4 <= num_columns; c += 4) {
    RegisterBlock<R, 4>(layer, x, x_stride, r0, c, init, epilogue);
  }
  for (; c + 2 <= num_columns; c += 2) {
    RegisterBlock<R, 2>(layer, x, x_stride, r0, c, init, epilogue);
  }
  for (; c < num_columns; ++c) RegisterBlock<R, 1>(layer, x, x_stride, r0, c, init, epilogue);
}

/// y = W x + init for columns [0, num_columns) of x (num_inputs x num_columns, column stride
/// x_stride). init(c, r) returns the initial value of row-vector r of column c (the bias, or more);
/// epilogue(c, r, value) consumes the result. Row-vectors go in panels of at most 4 (64 rows).
template <typename Init, typename Epilogue>
void RunLayer(const PackedLayer& layer, const float* x, Eigen::Index x_stride, int num_columns,
              Init&& init, Epilogue&& epilogue) {
  const int num_vectors = layer.num_vectors();
  int r0 = 0;
  for (; r0 + 4 <= num_vectors; r0 += 4) {
    RowPanel<4>(layer, x, x_stride, num_columns, r0, init, epilogue);
  }
  switch (num_vectors - r0) {
    case 3:
      RowPanel<3>(layer, x, x_stride, num_columns, r0, init, epilogue);
      break;
    case 2:
      RowPanel<2>(layer, x, x_stride, num_columns, r0, init, epilogue);
      break;
    case 1:
      RowPanel<1>(layer, x, x_stride, num_columns, r0, init, epilogue);
      break;
    default:
      break;
  }
}

/// The bias of `layer` as init.
inline auto BiasInit(const PackedLayer& layer) {
  const float* bias = layer.bias.data();
  return [bias](int /*column*/, int r) {
    return Eigen::internal::ploadu<Packet>(bias + r * kLanes);
  };
}

/// An epilogue that stores column c into y + c * y_stride (num_outputs rows), after the
/// activation if it is one of InRegisters (the others are left to the caller).
inline auto StoreEpilogue(const PackedLayer& layer, Activation activation, float* y,
                          Eigen::Index y_stride) {
  const int rows = layer.num_outputs;
  return [=](int c, int r, Packet value) {
    StoreRows(y + c * y_stride + r * kLanes, VectorRows(rows, r), Activate(activation, value));
  };
}

/// Applies `activation` to rows x columns of a tile of stride `stride` unless InRegisters did.
inline void ActivateTile(Activation activation, float* tile, int rows, int columns,
                         Eigen::Index stride) {
  if (InRegisters(activation)) return;
  if (stride == rows) {
    // One vector, so that narrow outputs (the 6-row decoders) still use full SIMD packets.
    Eigen::Map<Eigen::VectorXf> map(tile, static_cast<Eigen::Index>(rows) * columns);
    ApplyActivation(activation, map);
    return;
  }
  Eigen::Map<Eigen::MatrixXf, 0, Eigen::OuterStride<>> map(tile, rows, columns,
                                                           Eigen::OuterStride<>(stride));
  ApplyActivation(activation, map);
}

/// Runs one layer on a tile into `tile` (contiguous columns of num_outputs rows), applies
/// `activation`, then hands every row-vector to epilogue(c, r, value): for activations that are
/// not InRegisters, and for epilogues that overwrite the layer's own input.
template <typename Init, typename Epilogue>
void RunLayerThroughTile(const PackedLayer& layer, const float* x, Eigen::Index x_stride,
                         int num_columns, Init&& init, Activation activation, float* tile,
                         Epilogue&& epilogue) {
  const Eigen::Index tile_stride = layer.num_outputs;
  RunLayer(layer, x, x_stride, num_columns, init,
           StoreEpilogue(layer, activation, tile, tile_stride));
  ActivateTile(activation, tile, layer.num_outputs, num_columns, tile_stride);
  for (int c = 0; c < num_columns; ++c) {
    for (int r = 0; r < layer.num_vectors(); ++r) {
      epilogue(c, r,
               LoadRows(tile + c * tile_stride + r * kLanes, VectorRows(layer.num_outputs, r)));
    }
  }
}

/// Runs an MLP of packed layers on one tile of at most kTileColumns columns of x. The first layer
/// starts from first_init; every layer but the last applies `hidden` and writes into the scratch
/// tiles a and b; the last layer's activated output goes to last_epilogue(c, r, value), through
/// scratch tile c when `last` is not InRegisters or when through_tile (an epilogue that
/// overwrites x of a one-layer MLP). Scratch tiles hold at least max width x kTileColumns floats
/// at stride scratch_stride.
template <typename FirstInit, typename LastEpilogue>
void RunMlpTile(const std::vector<PackedLayer>& mlp, Activation hidden, Activation last,
                const float* x, Eigen::Index x_stride, int num_columns, FirstInit&& first_init,
                LastEpilogue&& last_epilogue, bool through_tile, float* scratch_a,
                float* scratch_b, float* scratch_c, Eigen::Index scratch_stride) {
  const int num_layers = static_cast<int>(mlp.size());
  const float* input = x;
  Eigen::Index input_stride = x_stride;
  float* scratch[2] = {scratch_a, scratch_b};
  for (int i = 0; i < num_layers; ++i) {
    const PackedLayer& layer = mlp[i];
    if (i == num_layers - 1) {
      if (through_tile || !InRegisters(last)) {
        if (i == 0) {
          RunLayerThroughTile(layer, input, input_stride, num_columns, first_init, last,
                              scratch_c, last_epilogue);
        } else {
          RunLayerThroughTile(layer, input, input_stride, num_columns, BiasInit(layer), last,
                              scratch_c, last_epilogue);
        }
      } else {
        auto epilogue = [&](int c, int r, Packet value) {
          last_epilogue(c, r, Activate(last, value));
        };
        if (i == 0) {
          RunLayer(layer, input, input_stride, num_columns, first_init, epilogue);
        } else {
          RunLayer(layer, input, input_stride, num_columns, BiasInit(layer), epilogue);
        }
      }
      break;
    }
    float* output = scratch[i % 2];
    auto store = StoreEpilogue(layer, hidden, output, scratch_stride);
    if (i == 0) {
      RunLayer(layer, input, input_stride, num_columns, first_init, store);
    } else {
      RunLayer(layer, input, input_stride, num_columns, BiasInit(layer), store);
    }
    ActivateTile(hidden, output, layer.num_outputs, num_columns, scratch_stride);
    input = output;
    input_stride = scratch_stride;
  }
}

}  // namespace gnn::internal

#endif  // GNN_INTERNAL_DENSE_KERNEL_H_
