// libFuzzer harness: the Vicon subject reader (VSK/VST) on arbitrary text. Bad input must raise
// InputError; any other exception, a crash or a sanitizer report is a finding. A subject that
// reads is turned into a template and a marker set for the humanoid (InputError allowed: a
// segment the humanoid lacks), and its own template is written back as a VSK with the subject's
// structure, which must read again.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/Vicon.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::optional<skelfit::ViconSubject> subject;
  try {
    subject = skelfit::parseViconSubject(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz-subject.vsk");
  } catch (const skelfit::InputError&) {
    return 0;
  }
  std::optional<skelfit::SkeletonTemplate> own;
  try {
    own = skelfit::viconTemplate(*subject);
    static const skelfit::SkeletonTemplate humanoid = skelfit::loadTemplate("humanoid");
    skelfit::viconMarkerSet(*subject, humanoid);
  } catch (const skelfit::InputError&) {
    return 0;
  }
  // Outside the try: an error reading back what was written is a finding.
  skelfit::parseViconSubject(skelfit::viconSubjectWithFit(*subject, *own), "written-subject.vsk");
  return 0;
}
