// VkResult -> Status, naming the call that failed.
#pragma once

#include <vulkan/vulkan.h>

#include "embodied/core/status.h"

namespace ep::vk {

const char* vk_result_name(VkResult r);
Status vk_status(VkResult r, const char* what);

}  // namespace ep::vk

#define EP_VK_RETURN_IF_ERROR(call, what)                 \
  do {                                                    \
    VkResult ep_vk_r_ = (call);                           \
    if (ep_vk_r_ != VK_SUCCESS) return ::ep::vk::vk_status(ep_vk_r_, what); \
  } while (0)
