// libFuzzer harness: the marker set reader on arbitrary text. Bad input must raise
// InputError; any other exception, a crash or a sanitizer report is a finding. A marker set that
// reads is written back, which must read again (an InputError there escapes and is a finding).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::optional<skelfit::MarkerSet> read;
  try {
    read = skelfit::parseMarkerSet(std::string(reinterpret_cast<const char*>(data), size),
                                   "fuzz-markerset.json");
  } catch (const skelfit::InputError&) {
    return 0;
  }
  // Outside the try: an error reading back what was written is a finding.
  skelfit::parseMarkerSet(skelfit::markerSetToJson(*read), "written-markerset.json");
  return 0;
}
