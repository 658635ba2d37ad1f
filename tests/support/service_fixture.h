// Test fixture for the service suites: a MotionSmootherService on a real loopback port, with
// a channel and stub to it; Start again to change the limits.
#ifndef POSEFAIR_TESTS_SUPPORT_SERVICE_FIXTURE_H_
#define POSEFAIR_TESTS_SUPPORT_SERVICE_FIXTURE_H_

#include <functional>
#include <memory>
#include <string>

#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "gtest/gtest.h"
#include "server/motion_smoother_service.h"
#include "server/worker_pool.h"

namespace posefair::testing {

class ServiceFixture : public ::testing::Test {
 protected:
  void SetUp() override { Start(ServiceLimits()); }

  // `configure` (optional) sets the service up before it starts (metrics, logging).
  void Start(ServiceLimits limits,
             const std::function<void(MotionSmootherService&)>& configure = {}) {
    server_.reset();
    service_ = std::make_unique<MotionSmootherService>(pool_, limits);
    if (configure) configure(*service_);
    grpc::EnableDefaultHealthCheckService(true);
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(service_.get());
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                   grpc::InsecureChannelCredentials());
    stub_ = v1::MotionSmoother::NewStub(channel_);
  }

  WorkerPool pool_{2};
  std::unique_ptr<MotionSmootherService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::MotionSmoother::Stub> stub_;
};

}  // namespace posefair::testing

#endif  // POSEFAIR_TESTS_SUPPORT_SERVICE_FIXTURE_H_
