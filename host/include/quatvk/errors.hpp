// Exceptions. Everything quatvk throws derives from quatvk::Error; the CLI maps each kind to an
// exit code (InvalidArgument/InputError: 2, Vulkan errors: 3).
#pragma once

#include <stdexcept>
#include <string>

namespace quatvk {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Bad arguments to a library call (span sizes that do not match, unknown Euler sequence, ...).
class InvalidArgument : public Error {
public:
    using Error::Error;
};

/// Bad input data (file contents); the message names file, line and column where known.
class InputError : public Error {
public:
    using Error::Error;
};

/// Any failure of the Vulkan layer. `result` is the VkResult (as int, 0 where not applicable).
class VulkanError : public Error {
public:
    VulkanError(const std::string& what, int vkResult) : Error(what), result(vkResult) {}
    int result;
};

/// No Vulkan loader could be opened (libvulkan.so.1 missing).
class NoLoaderError : public VulkanError {
public:
    using VulkanError::VulkanError;
};

/// No usable Vulkan device; the message lists each device and why it was rejected, and says how
/// to install lavapipe.
class NoDeviceError : public VulkanError {
public:
    using VulkanError::VulkanError;
};

class DeviceLostError : public VulkanError {
public:
    using VulkanError::VulkanError;
};

class OutOfMemoryError : public VulkanError {
public:
    using VulkanError::VulkanError;
};

}  // namespace quatvk
