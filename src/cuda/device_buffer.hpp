#pragma once
// RAII owners of CUDA resources: device arrays, streams, events, graphs and cuBLAS handles (no
// global GPU state).

#include <cublas_v2.h>
#include <cuda_runtime.h>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "cuda/cuda_check.hpp"

namespace cardiobo::cuda {

/// A device array of T, freed on destruction.
template <class T>
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  explicit DeviceBuffer(std::size_t count) : count_(count) {
    if (count_ > 0) CARDIOBO_CUDA_CHECK(cudaMalloc(reinterpret_cast<void**>(&data_), count_ * sizeof(T)));
  }
  explicit DeviceBuffer(const std::vector<T>& host) : DeviceBuffer(host.size()) { upload(host); }
  ~DeviceBuffer() {
    if (data_) cudaFree(data_);
  }
  DeviceBuffer(DeviceBuffer&& other) noexcept : data_(other.data_), count_(other.count_) {
    other.data_ = nullptr;
    other.count_ = 0;
  }
  DeviceBuffer& operator=(DeviceBuffer&& other) noexcept {
    if (this != &other) {
      if (data_) cudaFree(data_);
      data_ = other.data_;
      count_ = other.count_;
      other.data_ = nullptr;
      other.count_ = 0;
    }
    return *this;
  }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;

  void upload(const std::vector<T>& host) {
    if (host.size() != count_) throw DeviceError("device buffer: size mismatch on upload");
    if (count_ == 0) return;
    CARDIOBO_CUDA_CHECK(cudaMemcpy(data_, host.data(), count_ * sizeof(T), cudaMemcpyHostToDevice));
    // From pageable memory the transfer may still be under way when cudaMemcpy returns, and
    // kernels on the non-blocking streams the simulators and the VAE use do not wait for it.
    CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(cudaStreamLegacy));
  }
  std::vector<T> download() const {
    std::vector<T> host(count_);
    if (count_ > 0) CARDIOBO_CUDA_CHECK(cudaMemcpy(host.data(), data_, count_ * sizeof(T), cudaMemcpyDeviceToHost));
    return host;
  }
  T* data() { return data_; }
  const T* data() const { return data_; }
  std::size_t size() const { return count_; }

 private:
  T* data_ = nullptr;
  std::size_t count_ = 0;
};

/// Makes @p buffer hold at least @p count elements, reallocating (contents lost) only to grow: the
/// per-run arrays of a simulator that is run many times.
template <class T>
void grow_to(DeviceBuffer<T>& buffer, std::size_t count) {
  if (buffer.size() < count) buffer = DeviceBuffer<T>(count);
}

/// A page-locked host array of T, freed on destruction: copies from and to it run at the link's
/// speed and asynchronously, where pageable memory goes through the driver's staging buffer.
template <class T>
class PinnedBuffer {
 public:
  /// At least @p count elements; reallocates (contents lost) only to grow.
  void grow_to(std::size_t count) {
    if (count <= count_) return;
    host_.reset();
    count_ = 0;
    T* allocated = nullptr;
    CARDIOBO_CUDA_CHECK(cudaMallocHost(reinterpret_cast<void**>(&allocated), count * sizeof(T)));
    host_.reset(allocated);
    count_ = count;
  }
  T* data() { return host_.get(); }
  const T* data() const { return host_.get(); }
  std::size_t size() const { return count_; }

 private:
  struct FreeHost {
    void operator()(T* p) const { cudaFreeHost(p); }
  };
  std::unique_ptr<T, FreeHost> host_;
  std::size_t count_ = 0;
};

/// A cuBLAS handle, destroyed with its owner.
class CublasHandle {
 public:
  CublasHandle() {
    CARDIOBO_CUBLAS_CHECK(cublasCreate(&handle_));
  }
  ~CublasHandle() { cublasDestroy(handle_); }
  CublasHandle(const CublasHandle&) = delete;
  CublasHandle& operator=(const CublasHandle&) = delete;
  cublasHandle_t get() const { return handle_; }

 private:
  cublasHandle_t handle_ = nullptr;
};

/// A non-blocking stream, destroyed with its owner.
class CudaStream {
 public:
  CudaStream() { CARDIOBO_CUDA_CHECK(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking)); }
  ~CudaStream() { cudaStreamDestroy(stream_); }
  CudaStream(const CudaStream&) = delete;
  CudaStream& operator=(const CudaStream&) = delete;
  cudaStream_t get() const { return stream_; }

 private:
  cudaStream_t stream_ = nullptr;
};

/// A timing event.
class CudaEvent {
 public:
  CudaEvent() { CARDIOBO_CUDA_CHECK(cudaEventCreate(&event_)); }
  ~CudaEvent() { cudaEventDestroy(event_); }
  CudaEvent(const CudaEvent&) = delete;
  CudaEvent& operator=(const CudaEvent&) = delete;
  cudaEvent_t get() const { return event_; }
  /// Milliseconds from @p start to this event (both recorded; synchronises on this one).
  float since(const CudaEvent& start) const {
    CARDIOBO_CUDA_CHECK(cudaEventSynchronize(event_));
    float ms = 0.0f;
    CARDIOBO_CUDA_CHECK(cudaEventElapsedTime(&ms, start.event_, event_));
    return ms;
  }

 private:
  cudaEvent_t event_ = nullptr;
};

/// An instantiated CUDA graph captured from a stream: the captured graph is kept only until it is
/// instantiated.
class CudaGraphExec {
 public:
  CudaGraphExec() = default;
  /// Ends the capture begun on @p stream and instantiates it.
  static CudaGraphExec end_capture(cudaStream_t stream) {
    cudaGraph_t graph = nullptr;
    CARDIOBO_CUDA_CHECK(cudaStreamEndCapture(stream, &graph));
    CudaGraphExec exec;
    const cudaError_t status = cudaGraphInstantiate(&exec.exec_, graph, 0);
    cudaGraphDestroy(graph);
    CARDIOBO_CUDA_CHECK(status);
    return exec;
  }
  ~CudaGraphExec() {
    if (exec_) cudaGraphExecDestroy(exec_);
  }
  CudaGraphExec(CudaGraphExec&& other) noexcept : exec_(other.exec_) { other.exec_ = nullptr; }
  CudaGraphExec& operator=(CudaGraphExec&& other) noexcept {
    if (this != &other) {
      if (exec_) cudaGraphExecDestroy(exec_);
      exec_ = other.exec_;
      other.exec_ = nullptr;
    }
    return *this;
  }
  CudaGraphExec(const CudaGraphExec&) = delete;
  CudaGraphExec& operator=(const CudaGraphExec&) = delete;
  void launch(cudaStream_t stream) const { CARDIOBO_CUDA_CHECK(cudaGraphLaunch(exec_, stream)); }

 private:
  cudaGraphExec_t exec_ = nullptr;
};

}  // namespace cardiobo::cuda
