#include "core/markup_checks.h"

#include <algorithm>
#include <cctype>

namespace mimic {

std::string CheckXmlNesting(const std::string& text, int max_depth) {
  const size_t n = text.size();
  size_t i = 0;
  int depth = 0, line = 1;
  auto too_deep = [&] { return ++depth > max_depth; };
  auto why = [&] {
    return "line " + std::to_string(line) + ": XML elements nested deeper than " +
           std::to_string(max_depth);
  };
  while (i < n) {
    const char c = text[i];
    if (c == '\n') ++line;
    if (c != '<') {
      ++i;
      continue;
    }
    if (text.compare(i, 4, "<!--") == 0) {
      const size_t end = text.find("-->", i + 4);
      if (end == std::string::npos) return "";  // never closed: every parser refuses it
      line += static_cast<int>(std::count(text.begin() + i, text.begin() + end, '\n'));
      i = end + 3;
      continue;
    }
    if (i + 1 < n && text[i + 1] == '/') {  // a closing tag
      if (depth > 0) --depth;
      i += 2;
      continue;
    }
    const unsigned char first = i + 1 < n ? static_cast<unsigned char>(text[i + 1]) : 0;
    const bool element = std::isalpha(first) || first == '_' || first == ':' || first >= 0x80;
    if (element && too_deep()) return why();
    // The rest of the tag (or of <?...?>, <!...>) to its '>' outside quotes; any
    // '<' on the way counts as one more element open.
    char quote = 0, previous = 0;
    for (++i; i < n; ++i) {
      const char d = text[i];
      if (d == '\n') ++line;
      if (d == '<' && too_deep()) return why();
      if (quote != 0) {
        if (d == quote) quote = 0;
      } else if (d == '"' || d == '\'') {
        quote = d;
      } else if (d == '>') {
        break;
      }
      previous = d;
    }
    if (element && previous == '/' && depth > 0) --depth;  // <a/> closes itself
    ++i;
  }
  return "";
}

}  // namespace mimic
