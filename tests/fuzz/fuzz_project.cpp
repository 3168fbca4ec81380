// libFuzzer harness: the project reader on arbitrary text (trial paths resolve under a folder
// that does not exist). Bad input must raise InputError; any other exception, a crash or a
// sanitizer report is a finding. A project that reads is written back, which must read again
// (an InputError there escapes and is a finding).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "skelfit/core/Error.h"
#include "skelfit/core/Project.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path file = "/nonexistent-skelfit-fuzz/actor.skelfit";
  std::optional<skelfit::Project> read;
  try {
    read = skelfit::parseProject(std::string(reinterpret_cast<const char*>(data), size), file);
  } catch (const skelfit::InputError&) {
    return 0;
  }
  // Outside the try: an error reading back what was written is a finding.
  skelfit::parseProject(skelfit::projectToJson(*read, file), file);
  return 0;
}
