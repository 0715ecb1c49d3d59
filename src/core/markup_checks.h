// Checks on a file's text before a library parses it. The parsers mimic hands
// user files to recurse once per nesting level with no limit of their own, so
// that a few hundred kilobytes of "<a><a><a>..." overflow the stack: OpenCV's
// FileStorage XML (and JSON), TinyXML under urdfdom, assimp's Collada reader.
// Internal to the library.
#pragma once

#include <string>

namespace mimic {

// The deepest XML elements that mimic's own XML files (cameras, URDFs) need
// is 5; a deeper nesting than this is refused from the text.
constexpr int kMaxMarkupDepth = 64;

// "" when TEXT's XML elements nest at most MAX_DEPTH deep; otherwise why not,
// naming the line: "line 3: XML elements nested deeper than 64". Errs on the
// side of counting too deep: comments are skipped, but a '<' anywhere else
// (inside a quoted attribute value, a <!DOCTYPE> or a CDATA section too)
// counts as an element opened, as a parser that reads it so would recurse.
std::string CheckXmlNesting(const std::string& text, int max_depth = kMaxMarkupDepth);

}  // namespace mimic
