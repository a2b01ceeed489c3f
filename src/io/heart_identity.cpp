// A heart's identity in a file's /meta group (io/heart_identity.hpp).

#include "cardiobo/io/heart_identity.hpp"

#include <string>

#include "cardiobo/support/error.hpp"
#include "cardiobo/support/hash.hpp"
#include "cardiobo/io/hdf5.hpp"

namespace cardiobo {

void write_heart_identity(h5::File& file, const HeartIdentity& identity) {
  file.set_attribute("/meta", "heart_nodes", static_cast<std::int64_t>(identity.nodes));
  file.set_attribute("/meta", "heart_checksum", hash_text(identity.checksum));
}

HeartIdentity read_heart_identity(const h5::File& file) {
  HeartIdentity identity;
  identity.nodes = static_cast<long>(file.attribute_int("/meta", "heart_nodes"));
  const std::string text = file.attribute_string("/meta", "heart_checksum");
  const bool well_formed = text.size() == 18 && text.compare(0, 2, "0x") == 0 &&
                           text.find_first_not_of("0123456789abcdef", 2) == std::string::npos;
  if (!well_formed) {
    throw FileError(file.name() + ": /meta@heart_checksum: '" + text + "', expected 0x and 16 hex digits");
  }
  identity.checksum = std::stoull(text.substr(2), nullptr, 16);
  return identity;
}

void require_same_heart(const h5::File& file, const HeartIdentity& found, const HeartIdentity& expected) {
  if (found == expected) return;
  throw FileError(file.name() + ": /meta@heart_checksum: made for another heart (" + found.describe() +
                  "), this heart has " + expected.describe());
}

}  // namespace cardiobo
