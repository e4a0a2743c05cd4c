#pragma once
// RFC 4648 base64 (standard alphabet, '=' padding; whitespace ignored), for images embedded in
// JSON requests.
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace cumulus {

// nullopt when `text` is not valid base64.
std::optional<std::vector<uint8_t>> base64Decode(std::string_view text);
std::string base64Encode(const std::vector<uint8_t>& bytes);

}  // namespace cumulus
