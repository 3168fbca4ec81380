#include "CommandSupport.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <unistd.h>

#include "skelfit/core/Error.h"

namespace skelfit::cli {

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

bool parseFaultsMode(const std::string& text, bool* detect, std::string* why) {
  if (text != "detect" && text != "ignore") {
    *why = "--faults must be detect or ignore";
    return false;
  }
  *detect = text == "detect";
  return true;
}

bool parseThreads(const std::string& text, int* threads, std::string* why) {
  try {
    size_t used = 0;
    const int parsed = std::stoi(text, &used);
    if (used != text.size() || parsed < 1 || parsed > 256) throw 0;
    *threads = parsed;
    return true;
  } catch (...) {
    *why = "--threads must be a whole number from 1 to 256";
    return false;
  }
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

bool standardErrorIsTerminal() { return isatty(STDERR_FILENO) == 1; }

ProgressLine::ProgressLine(std::string command, bool quiet)
    : command_(std::move(command)), enabled_(!quiet && standardErrorIsTerminal()) {}

ProgressLine::~ProgressLine() { clear(); }

bool ProgressLine::update(const std::string& stage, double fraction) {
  if (!enabled_) return true;
  const std::lock_guard<std::mutex> lock(mutex_);
  const Clock::time_point now = Clock::now();
  const bool newStage = stage != stage_;
  if (newStage) {
    stage_ = stage;
    stageStart_ = now;
  } else if (now - lastShown_ < std::chrono::milliseconds(100) && fraction < 1.0) {
    return true;  // at most ten lines a second
  }
  lastShown_ = now;
  fraction = std::isfinite(fraction) ? std::clamp(fraction, 0.0, 1.0) : 0.0;
  const double elapsed = std::chrono::duration<double>(now - stageStart_).count();
  char line[256];
  if (fraction >= 0.02 && fraction < 1.0 && elapsed >= 0.5) {
    const double left = elapsed * (1.0 - fraction) / fraction;
    std::snprintf(line, sizeof line, "skelfit %s: %s %3.0f%%, about %.0f s left",
                  command_.c_str(), stage_.c_str(), 100.0 * fraction, std::ceil(left));
  } else {
    std::snprintf(line, sizeof line, "skelfit %s: %s %3.0f%%", command_.c_str(), stage_.c_str(),
                  100.0 * fraction);
  }
  std::cerr << "\r" << line << "\033[K" << std::flush;
  shown_ = true;
  return true;
}

void ProgressLine::clear() {
  if (!enabled_) return;
  const std::lock_guard<std::mutex> lock(mutex_);
  if (shown_) std::cerr << "\r\033[K" << std::flush;
  shown_ = false;
  stage_.clear();
}

}  // namespace skelfit::cli
