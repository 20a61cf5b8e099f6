// TextFrame: the header of a final unmasked text frame in its three length encodings
// (RFC 6455 §5.2), and the UTF-8 check that decides whether a text may be framed.
#include <gtest/gtest.h>

#include "server/text_frame.hpp"

namespace phui::server {
namespace {

std::vector<unsigned> u8(const std::string& s) {
  std::vector<unsigned> b;
  for (char c : s) b.push_back(static_cast<unsigned char>(c));
  return b;
}

TEST(TextFrame, HeaderUsesTheShortestLengthEncoding) {
  EXPECT_EQ(u8(text_frame_header(0)), (std::vector<unsigned>{0x81, 0}));
  EXPECT_EQ(u8(text_frame_header(125)), (std::vector<unsigned>{0x81, 125}));
  EXPECT_EQ(u8(text_frame_header(126)), (std::vector<unsigned>{0x81, 126, 0, 126}));
  EXPECT_EQ(u8(text_frame_header(3500)), (std::vector<unsigned>{0x81, 126, 0x0D, 0xAC}));
  EXPECT_EQ(u8(text_frame_header(65535)), (std::vector<unsigned>{0x81, 126, 0xFF, 0xFF}));
  EXPECT_EQ(u8(text_frame_header(65536)), (std::vector<unsigned>{0x81, 127, 0, 0, 0, 0, 0, 1, 0, 0}));
}

TEST(TextFrame, Utf8CheckAcceptsAsciiAndMultibyteAndRejectsBrokenSequences) {
  EXPECT_TRUE(is_valid_utf8(""));
  EXPECT_TRUE(is_valid_utf8(R"({"op":"telemetry","channel":"vehicle/uav1","t_s":1.25})"));
  EXPECT_TRUE(is_valid_utf8("F\xCC\x82_int \xE2\x86\x92 uav-\xC3\xA9t\xC3\xA9"));  // F̂, →, é
  EXPECT_TRUE(is_valid_utf8("\xF0\x9F\x9A\x81"));                                   // 4 bytes
  EXPECT_FALSE(is_valid_utf8("abc\xFF"));                  // never valid
  EXPECT_FALSE(is_valid_utf8("abcdefgh\xC3"));             // truncated at the end
  EXPECT_FALSE(is_valid_utf8("ab\xE2\x28\xA1 long ascii tail"));  // bad continuation
  EXPECT_FALSE(is_valid_utf8("\xED\xA0\x80"));             // UTF-16 surrogate
  EXPECT_FALSE(is_valid_utf8("\xC0\xAF"));                 // overlong '/'
}

}  // namespace
}  // namespace phui::server
