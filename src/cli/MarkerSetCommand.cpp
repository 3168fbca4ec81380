// skelfit markerset FILE [--template T]: prints a marker set as SkelFit understood it.

#include <iostream>

#include "Commands.h"
#include "CommandSupport.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/Vicon.h"

namespace skelfit::cli {

namespace {

constexpr const char* kMarkerSetUsage =
    "usage: skelfit markerset cmu41|plugin-gait|opensim-gait2354|FILE.json|FILE.vsk|FILE.vst "
    "[--template humanoid|FILE]";

}  // namespace

int runMarkerSet(const Arguments& arguments) {
  std::string file, templateName = "humanoid", why;
  for (size_t i = 0; i < arguments.size(); ++i) {
    const std::string& a = arguments[i];
    if (a == "--template") {
      if (!optionValue(arguments, &i, &templateName, &why)) {
        printError(why + " (" + kMarkerSetUsage + ")");
        return kExitBadInput;
      }
    } else if (!a.empty() && a[0] == '-') {
      printError("unknown option '" + a + "' (" + kMarkerSetUsage + ")");
      return kExitBadInput;
    } else if (file.empty()) {
      file = a;
    } else {
      printError(std::string("more than one marker set given (") + kMarkerSetUsage + ")");
      return kExitBadInput;
    }
  }
  if (file.empty()) {
    printError(std::string("no marker set given (") + kMarkerSetUsage + ")");
    return kExitBadInput;
  }
  std::string context = file;
  try {
    if (isViconSubjectPath(file)) {
      const ViconSubject subject = readViconSubject(file);
      context = templateName;
      const SkeletonTemplate skeleton = isViconSubjectPath(templateName)
                                            ? viconTemplate(readViconSubject(templateName))
                                            : loadTemplate(templateName);
      context = file;
      std::cout << markerSetToJson(viconMarkerSet(subject, skeleton));
    } else {
      std::cout << markerSetToJson(loadMarkerSet(file));
    }
    return kExitOk;
  } catch (const std::exception& error) {
    printError(errorMessage(error, context));
    return kExitBadInput;
  }
}

}  // namespace skelfit::cli
