#pragma once
/// @file support/host_device.hpp
/// @brief CARDIOBO_HOST_DEVICE: `__host__ __device__` under nvcc, nothing elsewhere, for the
///        header-only maths that the CPU code and the CUDA kernels share (aliev_panfilov_math.hpp).

#ifndef CARDIOBO_HOST_DEVICE
#ifdef __CUDACC__
#define CARDIOBO_HOST_DEVICE __host__ __device__
#else
#define CARDIOBO_HOST_DEVICE
#endif
#endif
