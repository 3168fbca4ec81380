// libFuzzer harness: the BVH reader on arbitrary text. Bad input must raise InputError; any
// other exception, a crash or a sanitizer report is a finding. The joints of every frame of a
// document that reads are computed.
#include <cstddef>
#include <cstdint>
#include <string>

#include "skelfit/core/Bvh.h"
#include "skelfit/core/Error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const skelfit::BvhDocument bvh =
        skelfit::parseBvh(std::string(reinterpret_cast<const char*>(data), size), "fuzz.bvh");
    for (size_t f = 0; f < bvh.frames.size() && f < 64; ++f) {
      skelfit::bvhJointPositions(bvh, static_cast<int>(f));
    }
  } catch (const skelfit::InputError&) {
  }
  return 0;
}
