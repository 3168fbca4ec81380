// SHA-256 against the FIPS 180-4 / NIST example vectors.
#include <gtest/gtest.h>

#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Sha256.h"

using namespace skelfit;

TEST(Sha256, MatchesNistVectors) {
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, IncrementalUpdatesEqualOneShot) {
  const std::string text(1000, 'x');
  Sha256 hash;
  for (size_t i = 0; i < text.size(); i += 7) hash.update(text.substr(i, 7));
  EXPECT_EQ(hash.hexDigest(), sha256Hex(text));
}

TEST(Sha256, FileDigestAndMissingFileError) {
  const auto directory = test::scratchDirectory("sha256");
  test::writeFileBytes(directory / "a.bin", "abc");
  EXPECT_EQ(sha256OfFile(directory / "a.bin"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  try {
    sha256OfFile(directory / "missing.bin");
    FAIL() << "no error for a missing file";
  } catch (const InputError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::kIo);
    EXPECT_NE(std::string(error.what()).find("missing.bin"), std::string::npos);
  }
}
