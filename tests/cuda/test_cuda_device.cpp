// The CUDA device plumbing (ctest label cuda): skipped where no device is visible; CI compiles it.

#include <gtest/gtest.h>

#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/support/version.hpp"

namespace cardiobo {
namespace {

TEST(CudaDevice, ResolvesToTheVisibleDevice) {
  if (!built_with_cuda() || cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const Device device = resolve_device("cuda");
  EXPECT_EQ(device.kind, DeviceKind::Cuda);
  EXPECT_EQ(device.cuda_ordinal, 0);
  EXPECT_NE(device.description.find("cuda:0"), std::string::npos) << device.description;
  // One device per rank: rank r uses device r % count.
  EXPECT_EQ(resolve_device("cuda", cuda_device_count()).cuda_ordinal, 0);
  EXPECT_EQ(resolve_device("auto").kind, DeviceKind::Cuda);
}

TEST(CudaDevice, AbsentDeviceIsAClearError) {
  if (cuda_device_count() > 0) GTEST_SKIP() << "a CUDA device is visible";
  EXPECT_THROW(resolve_device("cuda"), DeviceError);
  EXPECT_EQ(resolve_device("auto").kind, DeviceKind::Cpu);
}

}  // namespace
}  // namespace cardiobo
