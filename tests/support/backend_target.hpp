#pragma once
// The backends a test written once runs on (tests/backend): the device kind and precision of each
// instance, its name (cpu_float32, cpu_float64, cuda_float32: the ctest filters "*/cpu_*" and
// "*/cuda_*" label them), and the fixture that skips the CUDA instances without a device.

#include <gtest/gtest.h>

#include <ostream>
#include <string>

#include "cardiobo/support/device.hpp"

namespace cardiobo::test {

struct BackendTarget {
  DeviceKind kind;
  Precision precision;
};

inline std::string name_of(const BackendTarget& target) {
  return to_string(target.kind) + (target.precision == Precision::Float64 ? "_float64" : "_float32");
}

inline std::string target_name(const ::testing::TestParamInfo<BackendTarget>& info) { return name_of(info.param); }

inline void PrintTo(const BackendTarget& target, std::ostream* out) { *out << name_of(target); }

class BackendTest : public ::testing::TestWithParam<BackendTarget> {
 protected:
  void SetUp() override {
    if (GetParam().kind == DeviceKind::Cuda && cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
    device = GetParam().kind == DeviceKind::Cuda ? resolve_device("cuda") : cpu_device();
  }
  Device device;
};

}  // namespace cardiobo::test
