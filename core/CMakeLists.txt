# posefair_core: the fairing math (Eigen + Abseil only; no gRPC, protobuf or files).
add_library(posefair_core
  adaptive_fairing.cc
  banded.cc
  curve_fairing.cc
  cross_validation.cc
  cutoff.cc
  energy_band.cc
  fixed_lag_smoother.cc
  gaps.cc
  gradient_descent.cc
  initial_guess.cc
  live_strength.cc
  one_euro_filter.cc
  orientation_fairing.cc
  orientation_objective.cc
  position_fairing.cc
  position_objective.cc
  robust_loss.cc
  sign.cc
  smoother.cc
  stream_smoother.cc
  timeline.cc
  validation.cc
)
target_include_directories(posefair_core PUBLIC ${PROJECT_SOURCE_DIR})
# Let the compiler fuse a*b+c into FMA where the target has it (aarch64; not the x86-64
# baseline). ISO C++ mode turns this off by default;
# it rounds once instead of twice.
target_compile_options(posefair_core PRIVATE -ffp-contract=fast)
# Live automatic strength chooses its weights on a thread of its own (live_strength.cc).
find_package(Threads REQUIRED)
target_link_libraries(posefair_core PUBLIC
  Threads::Threads
  Eigen3::Eigen
  absl::status
  absl::statusor
  absl::strings
  absl::span
)
