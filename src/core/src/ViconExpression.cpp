// Parameter expressions of Vicon subject files: a small recursive-descent evaluator.
//
//   expression := term (('+' | '-') term)*
//   term       := factor (('*' | '/') factor)*
//   factor     := ('+' | '-') factor | number | name | '(' expression ')'

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>

#include "skelfit/core/Error.h"
#include "skelfit/core/Vicon.h"

namespace skelfit {

namespace {

/// Longest expression text accepted, and deepest nesting of parentheses and signs.
constexpr size_t kMaxExpressionLength = 4096;
constexpr int kMaxExpressionDepth = 64;

struct Token {
  enum Kind { kNumber, kName, kOperator, kOpen, kClose } kind;
  std::string text;
  double number = 0.0;
  bool spaceBefore = false;
  bool spaceAfter = false;
};

bool isNameStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool isNameChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

std::string inQuotes(const std::string& text) { return "\"" + text + "\""; }

[[noreturn]] void fail(const std::string& file, const std::string& where,
                       const std::string& problem) {
  throw InputError(ErrorKind::kInvalid, file, (where.empty() ? "" : where + ": ") + problem);
}

std::vector<Token> tokenize(const std::string& text, const std::string& file,
                            const std::string& where) {
  if (text.size() > kMaxExpressionLength) {
    fail(file, where, "expression longer than " + std::to_string(kMaxExpressionLength) +
                          " characters");
  }
  std::vector<Token> tokens;
  size_t i = 0;
  bool space = false;
  while (i < text.size()) {
    const char c = text[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      space = true;
      if (!tokens.empty()) tokens.back().spaceAfter = true;
      ++i;
      continue;
    }
    Token token{Token::kOperator, "", 0.0, space, false};
    space = false;
    if (std::isdigit(static_cast<unsigned char>(c)) || c == '.') {
      size_t end = i;
      while (end < text.size() &&
             (std::isdigit(static_cast<unsigned char>(text[end])) || text[end] == '.')) {
        ++end;
      }
      if (end < text.size() && (text[end] == 'e' || text[end] == 'E')) {
        size_t exponent = end + 1;
        if (exponent < text.size() && (text[exponent] == '+' || text[exponent] == '-')) {
          ++exponent;
        }
        if (exponent < text.size() && std::isdigit(static_cast<unsigned char>(text[exponent]))) {
          end = exponent;
          while (end < text.size() && std::isdigit(static_cast<unsigned char>(text[end]))) ++end;
        }
      }
      token.kind = Token::kNumber;
      token.text = text.substr(i, end - i);
      char* stop = nullptr;
      token.number = std::strtod(token.text.c_str(), &stop);
      if (stop != token.text.c_str() + token.text.size() || !std::isfinite(token.number)) {
        fail(file, where, "bad number " + inQuotes(token.text) + " in " + inQuotes(text));
      }
      if (end < text.size() && isNameChar(text[end])) {
        fail(file, where, "bad number " + inQuotes(text.substr(i, end - i + 1)) + " in " +
                              inQuotes(text));
      }
      i = end;
    } else if (isNameStart(c)) {
      size_t end = i;
      while (end < text.size() && isNameChar(text[end])) ++end;
      token.kind = Token::kName;
      token.text = text.substr(i, end - i);
      i = end;
    } else if (c == '+' || c == '-' || c == '*' || c == '/') {
      token.kind = Token::kOperator;
      token.text = std::string(1, c);
      ++i;
    } else if (c == '(' || c == ')') {
      token.kind = c == '(' ? Token::kOpen : Token::kClose;
      token.text = std::string(1, c);
      ++i;
    } else {
      fail(file, where, "unexpected character '" + std::string(1, c) + "' in " + inQuotes(text));
    }
    tokens.push_back(token);
  }
  return tokens;
}

class Parser {
 public:
  Parser(const std::vector<Token>& tokens, const std::string& text,
         const std::function<double(const std::string&)>* lookup, const std::string& file,
         const std::string& where)
      : tokens_(tokens), text_(text), lookup_(lookup), file_(file), where_(where) {}

  /// Parses one expression; in a vector, stops before a sign that starts the next component.
  double expression(bool inVector, int depth) {
    if (depth > kMaxExpressionDepth) error("expression nested too deeply");
    double value = term(depth);
    while (position_ < tokens_.size() && tokens_[position_].kind == Token::kOperator &&
           (tokens_[position_].text == "+" || tokens_[position_].text == "-")) {
      const Token& sign = tokens_[position_];
      if (inVector && sign.spaceBefore && !sign.spaceAfter) break;  // "-x": next component
      ++position_;
      const double right = term(depth);
      value = sign.text == "+" ? value + right : value - right;
    }
    return value;
  }

  bool atEnd() const { return position_ >= tokens_.size(); }
  size_t position() const { return position_; }
  const Token& current() const { return tokens_[position_]; }

  [[noreturn]] void error(const std::string& problem) const {
    fail(file_, where_, problem + " in " + inQuotes(text_));
  }

 private:
  double term(int depth) {
    double value = factor(depth);
    while (position_ < tokens_.size() && tokens_[position_].kind == Token::kOperator &&
           (tokens_[position_].text == "*" || tokens_[position_].text == "/")) {
      const bool multiply = tokens_[position_].text == "*";
      ++position_;
      const double right = factor(depth);
      if (!multiply && right == 0.0) error("division by zero");
      value = multiply ? value * right : value / right;
    }
    return value;
  }

  double factor(int depth) {
    if (depth > kMaxExpressionDepth) error("expression nested too deeply");
    if (position_ >= tokens_.size()) error("expression ends early");
    const Token& token = tokens_[position_];
    switch (token.kind) {
      case Token::kNumber:
        ++position_;
        return token.number;
      case Token::kName:
        ++position_;
        return lookup_ ? (*lookup_)(token.text) : 0.0;
      case Token::kOpen: {
        ++position_;
        const double value = expression(false, depth + 1);
        if (position_ >= tokens_.size() || tokens_[position_].kind != Token::kClose) {
          error("missing ')'");
        }
        ++position_;
        return value;
      }
      case Token::kOperator:
        if (token.text == "-" || token.text == "+") {
          ++position_;
          const double value = factor(depth + 1);
          return token.text == "-" ? -value : value;
        }
        error("unexpected '" + token.text + "'");
      case Token::kClose:
        error("unexpected ')'");
    }
    error("unexpected token");
  }

  const std::vector<Token>& tokens_;
  const std::string& text_;
  const std::function<double(const std::string&)>* lookup_;
  const std::string& file_;
  const std::string& where_;
  size_t position_ = 0;
};

}  // namespace

double evaluateViconExpression(const std::string& text,
                               const std::function<double(const std::string&)>& lookup,
                               const std::string& file, const std::string& where) {
  const std::vector<Token> tokens = tokenize(text, file, where);
  Parser parser(tokens, text, &lookup, file, where);
  if (tokens.empty()) parser.error("empty expression");
  const double value = parser.expression(false, 0);
  if (!parser.atEnd()) parser.error("unexpected '" + parser.current().text + "'");
  if (!std::isfinite(value)) parser.error("the value is not finite");
  return value;
}

std::vector<std::string> splitViconVector(const std::string& text, size_t count,
                                          const std::string& file, const std::string& where) {
  const std::vector<Token> tokens = tokenize(text, file, where);
  // Parse without evaluating names, recording where each component ends.
  Parser parser(tokens, text, nullptr, file, where);
  std::vector<size_t> ends;
  while (!parser.atEnd()) {
    parser.expression(true, 0);
    ends.push_back(parser.position());
  }
  if (ends.size() != count) {
    fail(file, where, "expected " + std::to_string(count) + " values, found " +
                          std::to_string(ends.size()) + " in " + inQuotes(text));
  }
  std::vector<std::string> components;
  size_t begin = 0;
  for (size_t end : ends) {
    std::string component;
    for (size_t k = begin; k < end; ++k) {
      if (k > begin && tokens[k].spaceBefore) component += ' ';
      component += tokens[k].text;
    }
    components.push_back(component);
    begin = end;
  }
  return components;
}

void ViconParameters::add(Definition definition) {
  if (index_.count(definition.name)) {
    const Definition& first = definitions_[index_.at(definition.name)];
    throw InputError(ErrorKind::kInvalid, file_,
                     "line " + std::to_string(definition.line) + ": parameter " +
                         inQuotes(definition.name) + " is defined twice (also line " +
                         std::to_string(first.line) + ")");
  }
  index_[definition.name] = definitions_.size();
  definitions_.push_back(std::move(definition));
  cache_.clear();
}

double ViconParameters::value(const std::string& name, const std::string& where) const {
  if (const auto cached = cache_.find(name); cached != cache_.end()) return cached->second;
  const auto found = index_.find(name);
  if (found == index_.end()) {
    fail(file_, where, "undefined parameter " + inQuotes(name));
  }
  const Definition& definition = definitions_[found->second];
  const std::string here = "line " + std::to_string(definition.line) + ": parameter " +
                           inQuotes(name);
  if (std::find(evaluating_.begin(), evaluating_.end(), name) != evaluating_.end()) {
    std::string loop;
    for (auto it = std::find(evaluating_.begin(), evaluating_.end(), name);
         it != evaluating_.end(); ++it) {
      loop += *it + " -> ";
    }
    fail(file_, here, "defined through itself (" + loop + name + ")");
  }
  if (evaluating_.size() > 256) fail(file_, here, "parameters nested too deeply");
  double result = 0.0;
  if (!definition.expression.empty()) {
    evaluating_.push_back(name);
    try {
      result = evaluate(definition.expression, here + " EXPRESSION");
    } catch (...) {
      evaluating_.pop_back();
      throw;
    }
    evaluating_.pop_back();
  } else if (definition.hasValue) {
    result = definition.value;
  } else {
    fail(file_, where, "parameter " + inQuotes(name) + " (line " + std::to_string(definition.line) +
                           ") has no VALUE");
  }
  if (!(std::abs(result) <= kMaxViconMagnitude)) {
    fail(file_, here, "absurd value " + std::to_string(result));
  }
  cache_[name] = result;
  return result;
}

double ViconParameters::evaluate(const std::string& text, const std::string& where) const {
  return evaluateViconExpression(
      text, [&](const std::string& name) { return value(name, where); }, file_, where);
}

}  // namespace skelfit
