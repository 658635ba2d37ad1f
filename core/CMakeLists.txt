# core/: the fairing math in three layered libraries, arrows one way only
# (live -> batch -> numerics; tests/core/layering_test.py checks the includes). Eigen + Abseil
# only: no gRPC, protobuf or files. posefair_core is the three together.

# Let the compiler fuse a*b+c into FMA where the target has it (aarch64; not the x86-64
# baseline): it rounds once instead of twice. ISO C++ mode turns this off by default.
set(POSEFAIR_CORE_FLAGS -ffp-contract=fast)
set(POSEFAIR_INCLUDE_ROOT $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include>)

# numerics: quaternion exp/log and Jacobians, the timeline, banded LDL^T and selected
# inversion, large buffers, cutoff <-> weight.
add_library(posefair_numerics
  numerics/cutoff.cc
  numerics/internal/banded.cc
  numerics/internal/energy_band.cc
  numerics/internal/timeline.cc
)
target_include_directories(posefair_numerics PUBLIC ${POSEFAIR_INCLUDE_ROOT})
target_compile_options(posefair_numerics PRIVATE ${POSEFAIR_CORE_FLAGS})
target_link_libraries(posefair_numerics PUBLIC Eigen3::Eigen absl::status absl::statusor
                      absl::span)

# batch: the eq. (22)/(23) objectives and solvers, GCV, robust loss, gaps, SmoothTrack.
add_library(posefair_batch
  batch/smoother.cc
  batch/summary.cc
  batch/internal/adaptive_fairing.cc
  batch/internal/cross_validation.cc
  batch/internal/curve_fairing.cc
  batch/internal/gaps.cc
  batch/internal/gradient_descent.cc
  batch/internal/chordal_start.cc
  batch/internal/initial_guess.cc
  batch/internal/orientation_fairing.cc
  batch/internal/orientation_objective.cc
  batch/internal/position_fairing.cc
  batch/internal/position_objective.cc
  batch/internal/robust_loss.cc
  batch/internal/sign.cc
  batch/internal/smoothing_weight.cc
  batch/internal/validation.cc
)
target_compile_options(posefair_batch PRIVATE ${POSEFAIR_CORE_FLAGS})
target_link_libraries(posefair_batch PUBLIC posefair_numerics absl::strings absl::str_format)

# live: stream frames and exactly-once bookkeeping, fixed-lag fairing, 1-euro, live strength
# (which chooses its weights on a thread of its own).
find_package(Threads REQUIRED)
add_library(posefair_live
  live/fixed_lag_smoother.cc
  live/one_euro_filter.cc
  live/stream_smoother.cc
  live/internal/lag_aware_strength.cc
  live/internal/live_strength.cc
  live/internal/orientation_recursion.cc
  live/internal/position_recursion.cc
)
target_compile_options(posefair_live PRIVATE ${POSEFAIR_CORE_FLAGS})
target_link_libraries(posefair_live PUBLIC posefair_batch Threads::Threads)

add_library(posefair_core INTERFACE)
target_link_libraries(posefair_core INTERFACE posefair_live)
add_library(posefair::core ALIAS posefair_core)
