#pragma once
// Self-checking binary files (policies, checkpoints): a first line naming the format and version,
// a line with the byte length of a JSON header, the header (which records the payload's size and
// FNV-1a 64 checksum), then the binary payload. Written atomically; a truncated, padded or
// corrupted file is refused with a message that names it.

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "kessler/util/io.hpp"

namespace kessler {

inline void write_framed(const std::string& path, const std::string& magic, nlohmann::json header,
                         const std::string& payload) {
  header["payload_bytes"] = payload.size();
  header["payload_fnv1a64"] = fmt::format("{:016x}", fnv1a64(payload.data(), payload.size()));
  const std::string h = header.dump();
  write_atomic(path, fmt::format("{}\n{}\n{}", magic, h.size(), h) + payload);
}

// Returns (header, payload). Error is the exception type thrown; `what` names the format in
// messages ("policy file", "checkpoint"). `file_fnv1a64`, if given, receives the FNV-1a 64 checksum
// of the whole file as read (header included: what names this very file in records).
template <class Error>
std::pair<nlohmann::json, std::string> read_framed(const std::string& path, const std::string& magic,
                                                   const std::string& what,
                                                   std::uint64_t* file_fnv1a64 = nullptr) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("cannot open {} '{}'", what, path));
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string data = ss.str();
  auto bad = [&](const std::string& why) {
    return Error(fmt::format("{}: not a valid {}: {}", path, what, why));
  };
  const auto l1 = data.find('\n');
  if (l1 == std::string::npos || data.compare(0, l1, magic) != 0)
    throw bad(fmt::format("missing the '{}' first line", magic));
  const auto l2 = data.find('\n', l1 + 1);
  if (l2 == std::string::npos) throw bad("truncated header");
  std::size_t header_len = 0;
  try {
    header_len = std::stoull(data.substr(l1 + 1, l2 - l1 - 1));
  } catch (const std::exception&) { throw bad("line 2 must hold the header length"); }
  if (data.size() < l2 + 1 + header_len) throw bad("truncated header");
  nlohmann::json h;
  std::size_t payload_bytes = 0;
  std::string checksum;
  try {
    h = nlohmann::json::parse(data.substr(l2 + 1, header_len));
    payload_bytes = h.at("payload_bytes").get<std::size_t>();
    checksum = h.at("payload_fnv1a64").get<std::string>();
  } catch (const nlohmann::json::exception& e) { throw bad(std::string("header: ") + e.what()); }
  const std::size_t start = l2 + 1 + header_len;
  if (data.size() - start != payload_bytes)
    throw bad(fmt::format("payload is {} bytes, the header says {} (truncated or padded file)",
                          data.size() - start, payload_bytes));
  if (fmt::format("{:016x}", fnv1a64(data.data() + start, payload_bytes)) != checksum)
    throw bad("payload checksum mismatch (corrupt file)");
  if (file_fnv1a64) *file_fnv1a64 = fnv1a64(data.data(), data.size());
  return {std::move(h), data.substr(start)};
}

}  // namespace kessler
