// libFuzzer target: one core/io reader, chosen at compile time with
// -DMOCAP_FUZZ_READER=1..5 (ASF, AMC, BVH, CSV, Kinect TSV). The readers
// take paths, so each input is written to a per-process file first. For AMC
// the input is "ASF text" "\n#AMC\n" "AMC text".
#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <string>

#include "core/io/asf_amc_reader.h"
#include "core/io/bvh_reader.h"
#include "core/io/csv.h"
#include "core/io/kinect_tsv_reader.h"

#ifndef MOCAP_FUZZ_READER
#error "MOCAP_FUZZ_READER must be 1 (ASF), 2 (AMC), 3 (BVH), 4 (CSV) or 5 (TSV)"
#endif

namespace {

std::string WriteTemp(const std::string& name, const std::string& bytes) {
  const std::string path = "/tmp/mocap_fuzz_" + std::to_string(::getpid()) + "_" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
#if MOCAP_FUZZ_READER == 1
  (void)mocap::io::ReadAsf(WriteTemp("in.asf", bytes));
#elif MOCAP_FUZZ_READER == 2
  const size_t split = bytes.find("\n#AMC\n");
  if (split == std::string::npos) return 0;
  absl::StatusOr<mocap::io::AsfSkeleton> asf =
      mocap::io::ReadAsf(WriteTemp("in.asf", bytes.substr(0, split)));
  if (!asf.ok()) return 0;
  (void)mocap::io::ReadAmc(WriteTemp("in.amc", bytes.substr(split + 6)), *asf);
  (void)mocap::io::ReadAsfAmc(WriteTemp("in.asf", bytes.substr(0, split)),
                              WriteTemp("in.amc", bytes.substr(split + 6)));
#elif MOCAP_FUZZ_READER == 3
  (void)mocap::io::ReadBvh(WriteTemp("in.bvh", bytes));
#elif MOCAP_FUZZ_READER == 4
  (void)mocap::io::ReadCsv(WriteTemp("in.csv", bytes));
#elif MOCAP_FUZZ_READER == 5
  (void)mocap::io::ReadKinectTsv(WriteTemp("in.tsv", bytes));
#endif
  return 0;
}
