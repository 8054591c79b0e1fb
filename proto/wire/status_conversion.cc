#include "proto/wire/status_conversion.h"

#include <string>

#include "absl/strings/str_cat.h"

namespace mocap::wire {
namespace {

// Both enums number the canonical codes 0..16 identically (see
// absl/status/status.h and grpcpp/impl/codegen/status_code_enum.h).
constexpr int kLastCanonicalCode = 16;

}  // namespace

std::string TruncateForEcho(absl::string_view text, size_t max_bytes) {
  if (text.size() <= max_bytes) return std::string(text);
  size_t cut = max_bytes;
  // 10xxxxxx is a continuation byte: back up to the start of its sequence.
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0u) == 0x80u) --cut;
  return absl::StrCat(text.substr(0, cut), "... (", text.size(), " bytes)");
}

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const int code = static_cast<int>(status.code());
  const grpc::StatusCode grpc_code = code > 0 && code <= kLastCanonicalCode
                                         ? static_cast<grpc::StatusCode>(code)
                                         : grpc::StatusCode::UNKNOWN;
  return grpc::Status(grpc_code, TruncateForEcho(status.message(), kMaxStatusMessageBytes));
}

absl::Status FromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  const int code = static_cast<int>(status.error_code());
  const absl::StatusCode absl_code = code > 0 && code <= kLastCanonicalCode
                                         ? static_cast<absl::StatusCode>(code)
                                         : absl::StatusCode::kUnknown;
  return absl::Status(absl_code, status.error_message());
}

}  // namespace mocap::wire
