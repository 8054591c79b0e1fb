// HealthService: the rules of gRPC's built-in health service (health_service.h).
#include "server/health_service.h"

#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocap::server {
namespace {

using ::grpc::health::v1::HealthCheckResponse;
using ::testing::ElementsAre;
using ::testing::Optional;

TEST(HealthService, TheWholeServerStartsServingAndOtherNamesAreUnknown) {
  HealthService health;
  EXPECT_THAT(health.Status(""), Optional(HealthCheckResponse::SERVING));
  EXPECT_EQ(health.Status("mocap.refine.v1.Refiner"), std::nullopt);
}

TEST(HealthService, ANameIsKnownOnceSetAndTheBoolFormSetsEveryKnownName) {
  HealthService health;
  health.SetServingStatus("mocap.refine.v1.Refiner", true);
  EXPECT_THAT(health.Status("mocap.refine.v1.Refiner"), Optional(HealthCheckResponse::SERVING));
  health.SetServingStatus(false);
  EXPECT_THAT(health.Status(""), Optional(HealthCheckResponse::NOT_SERVING));
  EXPECT_THAT(health.Status("mocap.refine.v1.Refiner"), Optional(HealthCheckResponse::NOT_SERVING));
  EXPECT_EQ(health.Status("other"), std::nullopt);  // not made known by the bool form
  health.SetServingStatus(true);
  EXPECT_THAT(health.Status(""), Optional(HealthCheckResponse::SERVING));
}

TEST(HealthService, ShutdownIsNotServingForGood) {
  HealthService health;
  health.SetServingStatus("mocap.refine.v1.Refiner", true);
  health.Shutdown();
  health.SetServingStatus(true);
  health.SetServingStatus("mocap.refine.v1.Refiner", true);
  EXPECT_THAT(health.Status(""), Optional(HealthCheckResponse::NOT_SERVING));
  EXPECT_THAT(health.Status("mocap.refine.v1.Refiner"), Optional(HealthCheckResponse::NOT_SERVING));
}

TEST(HealthService, AWatcherGetsTheStatusAtOnceThenEachChangeUntilUnwatched) {
  HealthService health;
  std::vector<HealthStatus> seen;
  const int64_t id =
      health.Watch("mocap.refine.v1.Refiner", [&seen](HealthStatus s) { seen.push_back(s); });
  health.SetServingStatus("mocap.refine.v1.Refiner", true);
  health.SetServingStatus("mocap.refine.v1.Refiner", true);  // no change: not reported
  health.SetServingStatus("", false);                        // another name
  health.Shutdown();
  EXPECT_THAT(seen, ElementsAre(HealthCheckResponse::SERVICE_UNKNOWN, HealthCheckResponse::SERVING,
                                HealthCheckResponse::NOT_SERVING));
  health.Unwatch(id);
  HealthService other;
  std::vector<HealthStatus> after;
  const int64_t other_id = other.Watch("", [&after](HealthStatus s) { after.push_back(s); });
  other.Unwatch(other_id);
  other.SetServingStatus(false);
  EXPECT_THAT(after, ElementsAre(HealthCheckResponse::SERVING));
}

}  // namespace
}  // namespace mocap::server
