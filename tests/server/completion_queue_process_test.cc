// The completion-queue server as a process (server/completion_queue_server.h):
// the point of it is that no gRPC callback thread polls beside its own, so a
// service of the callback API slipping back into the process fails here.
#include <dirent.h>
#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "grpcpp/client_context.h"
#include "gtest/gtest.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "tests/server/grpc_probe.h"
#include "tests/server/server_process.h"
#include "tests/server/test_server.h"

namespace mocap::testing {
namespace {

using ::testing::Contains;
using ::testing::Not;

// The names of a process's threads (/proc/PID/task/*/comm).
std::vector<std::string> ThreadNames(pid_t pid) {
  std::vector<std::string> names;
  const std::string tasks = absl::StrCat("/proc/", pid, "/task");
  DIR* dir = ::opendir(tasks.c_str());
  if (dir == nullptr) return names;
  while (const dirent* entry = ::readdir(dir)) {
    if (entry->d_name[0] == '.') continue;
    names.push_back(std::string(
        absl::StripAsciiWhitespace(ReadFile(absl::StrCat(tasks, "/", entry->d_name, "/comm")))));
  }
  ::closedir(dir);
  return names;
}

// Every kind of call the server answers: a Refine stream (opened, then
// half-closed), DescribeSkeletons and a health check.
void UseEveryService(const Server& server) {
  auto channel = server.Channel();
  EXPECT_EQ(HealthCheck(channel, "mocap.refine.v1.Refiner").value_or(-1), 1);  // SERVING
  auto stub = v1::Refiner::NewStub(channel);
  {
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(20)));
    v1::DescribeSkeletonsRequest request;
    v1::DescribeSkeletonsResponse response;
    EXPECT_TRUE(stub->DescribeSkeletons(&context, request, &response).ok());
    EXPECT_GT(response.skeletons_size(), 0);
  }
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(20)));
  auto stream = stub->Refine(&context);
  v1::RefineRequest open;
  open.mutable_open()->set_skeleton("lower6");
  ASSERT_TRUE(stream->Write(open));
  v1::RefineResponse response;
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_TRUE(response.has_opened());
  stream->WritesDone();
  while (stream->Read(&response)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

TEST(CompletionQueueProcess, NoGrpcCallbackThreadRunsBesideTheQueueThread) {
  // The control: on the callback API gRPC runs its callback threads, so the
  // check below can fail.
  Server callback("threads_callback", {"--completion_queue_threads=0"});
  Server queues("threads_queues", {"--completion_queue_threads=1"});
  ASSERT_GT(callback.port(), 0);
  ASSERT_GT(queues.port(), 0);
  UseEveryService(callback);
  UseEveryService(queues);
  EXPECT_THAT(ThreadNames(callback.process().pid()), Contains("nexting_thread"));
  EXPECT_THAT(ThreadNames(queues.process().pid()), Not(Contains("nexting_thread")))
      << queues.process().log();
}

}  // namespace
}  // namespace mocap::testing
