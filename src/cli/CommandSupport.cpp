#include "CommandSupport.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "skelfit/core/Error.h"
#include "skelfit/solver/Referential.h"

namespace skelfit::cli {

namespace {

std::string number(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.3f", value);
  return buffer;
}

}  // namespace

bool optionValue(const Arguments& arguments, size_t* i, std::string* value, std::string* why) {
  if (*i + 1 >= arguments.size()) {
    *why = arguments[*i] + " needs a value";
    return false;
  }
  *value = arguments[++*i];
  return true;
}

std::string errorMessage(const std::exception& error, const std::string& context) {
  if (const auto* input = dynamic_cast<const InputError*>(&error)) {
    return input->file().empty() ? context + ": " + input->problem() : input->what();
  }
  return context + ": " + error.what();
}

std::string safeName(const std::string& text) {
  std::string out;
  for (char c : text) {
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '-';
  }
  return out.empty() ? "trial" : out;
}

std::string lowerExtension(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

nlohmann::ordered_json finite(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

bool parseNonNegative(const std::string& option, const std::string& text, double* value,
                      std::string* why) {
  char* end = nullptr;
  const double parsed = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(parsed) || parsed < 0.0) {
    *why = option + " needs a finite number >= 0, not '" + text + "'";
    return false;
  }
  *value = parsed;
  return true;
}

bool parseBvhUnits(const std::string& text, BvhUnits* units) {
  if (text == "mm") {
    *units = BvhUnits::kMillimetres;
  } else if (text == "cm") {
    *units = BvhUnits::kCentimetres;
  } else if (text == "m") {
    *units = BvhUnits::kMetres;
  } else {
    return false;
  }
  return true;
}

std::string jointsCsv(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                      const std::function<std::vector<Eigen::Vector3d>(int)>& jointsOfFrame) {
  std::string out = "frame,time";
  for (const Articulation& a : skeleton.articulations()) {
    out += "," + a.name + ".x," + a.name + ".y," + a.name + ".z";
  }
  out += "\n";
  for (int f = 0; f < trial.frameCount(); ++f) {
    out += std::to_string(trial.firstFrame() + f);
    char time[32];
    std::snprintf(time, sizeof time, ",%.6f", trial.time(f));
    out += time;
    const std::vector<Eigen::Vector3d> joints = jointsOfFrame(f);
    for (int j = 0; j < skeleton.articulationCount(); ++j) {
      const bool known = j < static_cast<int>(joints.size()) && isKnown(joints[j]);
      for (int c = 0; c < 3; ++c) {
        out += ",";
        if (known) out += number(joints[j][c]);
      }
    }
    out += "\n";
  }
  return out;
}

std::string posedJointsCsv(const MarkerTrial& trial, const GlobalResult& result) {
  return jointsCsv(trial, result.skeleton, [&](int f) {
    const bool posed = f < static_cast<int>(result.posed.size()) && result.posed[f];
    return posed ? jointPositions(result.skeleton, result.poses[f])
                 : std::vector<Eigen::Vector3d>();
  });
}

}  // namespace skelfit::cli
