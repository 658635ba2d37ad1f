// posefair-server's security flags as a process: TLS, mutual TLS and bearer tokens with
// throw-away certificates made by openssl at test time, and the refusal to listen beyond
// loopback with neither TLS nor a token.
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "client/client.h"
#include "client/live_stream.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/proto_support.h"
#include "tests/support/server_process.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::HasSubstr;

// A CA, a server certificate for localhost and 127.0.0.1, a client certificate it signed, and
// a second CA with a client certificate of its own (the wrong one).
class Certificates {
 public:
  Certificates() : dir_(::testing::TempDir() + "/posefair_tls_" + std::to_string(getpid())) {
    const std::string key = " -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes ";
    const std::string script =
        "set -e; mkdir -p " + dir_ + "; cd " + dir_ + "\n" +
        "for ca in ca other; do openssl req -x509" + key +
        "-keyout $ca.key -out $ca.pem -days 2 -subj /CN=posefair-test-$ca; done\n" +
        "sign() { openssl req" + key + "-keyout $1.key -out $1.csr -subj /CN=$1\n"
        "  printf \"$3\" > $1.ext\n"
        "  openssl x509 -req -in $1.csr -CA $2.pem -CAkey $2.key -CAcreateserial -out $1.pem "
        "-days 2 -extfile $1.ext; }\n"
        "sign server ca 'subjectAltName=DNS:localhost,IP:127.0.0.1\\nextendedKeyUsage=serverAuth'\n"
        "sign client ca 'extendedKeyUsage=clientAuth'\n"
        "sign stranger other 'extendedKeyUsage=clientAuth'\n"
        "printf '# tokens\\nold-token-7d1c\\ns3cr3t-token-42\\n' > tokens.txt\n";
    ok_ = std::system(("bash -c '" + Escape(script) + "' >/dev/null 2>&1").c_str()) == 0;
  }
  bool ok() const { return ok_; }
  std::string operator()(const std::string& name) const { return dir_ + "/" + name; }

 private:
  static std::string Escape(const std::string& s) {
    std::string out;
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out;
  }
  std::string dir_;
  bool ok_ = false;
};

const Certificates& Certs() {
  static const Certificates* certs = new Certificates();
  return *certs;
}

absl::Status SmoothVia(const ServerProcess& server, const ConnectionOptions& tls,
                       const std::string& token = "") {
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
      CreateServiceChannel(server.address(), tls);
  if (!channel.ok()) return channel.status();
  absl::StatusOr<v1::SmoothResponse> r =
      Client(*channel, token).Smooth({ToTrack(SyntheticCurve(50, 0.01), "t")}, {}, absl::Seconds(5));
  return r.status();
}

TEST(SecurityTest, TlsServesOnlyClientsThatTrustItsCertificate) {
  ASSERT_TRUE(Certs().ok()) << "openssl could not make the test certificates";
  ServerProcess server(POSEFAIR_SERVER, {"--tls_cert=" + Certs()("server.pem"),
                                         "--tls_key=" + Certs()("server.key")});
  ASSERT_GT(server.port(), 0);
  ConnectionOptions good;
  good.tls_ca = Certs()("ca.pem");
  EXPECT_TRUE(SmoothVia(server, good).ok());
  EXPECT_EQ(SmoothVia(server, ConnectionOptions()).code(), absl::StatusCode::kUnavailable);
  ConnectionOptions wrong_ca;
  wrong_ca.tls_ca = Certs()("other.pem");
  EXPECT_EQ(SmoothVia(server, wrong_ca).code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(server.log_so_far(), HasSubstr("TLS on, token authentication off"));
}

TEST(SecurityTest, MutualTlsRefusesClientsWithoutAValidCertificate) {
  ASSERT_TRUE(Certs().ok());
  ServerProcess server(POSEFAIR_SERVER, {"--tls_cert=" + Certs()("server.pem"),
                                         "--tls_key=" + Certs()("server.key"),
                                         "--tls_client_ca=" + Certs()("ca.pem")});
  ASSERT_GT(server.port(), 0);
  ConnectionOptions tls;
  tls.tls_ca = Certs()("ca.pem");
  EXPECT_EQ(SmoothVia(server, tls).code(), absl::StatusCode::kUnavailable);  // no certificate
  ConnectionOptions stranger = tls;
  stranger.tls_cert = Certs()("stranger.pem");
  stranger.tls_key = Certs()("stranger.key");
  EXPECT_EQ(SmoothVia(server, stranger).code(), absl::StatusCode::kUnavailable);
  ConnectionOptions client = tls;
  client.tls_cert = Certs()("client.pem");
  client.tls_key = Certs()("client.key");
  EXPECT_TRUE(SmoothVia(server, client).ok());
  EXPECT_THAT(server.log_so_far(), HasSubstr("TLS on (mutual)"));
}

TEST(SecurityTest, TokensGuardEveryCallButHealth) {
  ASSERT_TRUE(Certs().ok());
  ServerProcess server(POSEFAIR_SERVER, {"--auth_token_file=" + Certs()("tokens.txt")});
  ASSERT_GT(server.port(), 0);
  EXPECT_TRUE(SmoothVia(server, {}, "s3cr3t-token-42").ok());
  EXPECT_TRUE(SmoothVia(server, {}, "old-token-7d1c").ok());  // both tokens of the file
  const absl::Status missing = SmoothVia(server, {});
  EXPECT_EQ(missing.code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(SmoothVia(server, {}, "s3cr3t-token-4").code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(SmoothVia(server, {}, "s3cr3t-token-42x").code(), absl::StatusCode::kUnauthenticated);
  EXPECT_TRUE(CheckHealth(CreateServiceChannel(server.address()), absl::Seconds(5)).ok());
  // Live streams too.
  auto stub = v1::MotionSmoother::NewStub(CreateServiceChannel(server.address()));
  v1::StreamConfig config;
  absl::StatusOr<std::unique_ptr<LiveStream>> s =
      LiveStream::Open(*stub, config, [](const v1::StreamResponse&) {}, "wrong");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ((*s)->Finish().code(), absl::StatusCode::kUnauthenticated);
  // And the CLI's flag.
  const std::string cli = std::string(POSEFAIR_CLI) + " smooth " +
                          BundledDataPath("freiburg1_xyz-groundtruth.txt") + " -o /dev/null --server " +
                          server.address();
  EXPECT_EQ(std::system((cli + " --auth-token-file " + Certs()("tokens.txt") + " 2>/dev/null").c_str()), 0);
  EXPECT_NE(std::system((cli + " 2>/dev/null").c_str()), 0);
}

TEST(SecurityTest, BeyondLoopbackItNeedsTlsATokenOrInsecure) {
  ASSERT_TRUE(Certs().ok());
  {
    ServerProcess refused(POSEFAIR_SERVER, {"--listen=0.0.0.0:0"});
    EXPECT_EQ(refused.port(), 0);
    EXPECT_EQ(refused.Wait(), 2);
    EXPECT_THAT(refused.log(), HasSubstr("refusing to listen on 0.0.0.0:0"));
  }
  {
    ServerProcess insecure(POSEFAIR_SERVER, {"--listen=0.0.0.0:0", "--insecure"});
    EXPECT_GT(insecure.port(), 0);
    EXPECT_THAT(insecure.log_so_far(), HasSubstr("WARNING: listening on 0.0.0.0:0 without TLS"));
  }
  {
    ServerProcess tokened(POSEFAIR_SERVER,
                          {"--listen=0.0.0.0:0", "--auth_token_file=" + Certs()("tokens.txt")});
    EXPECT_GT(tokened.port(), 0);
  }
}

}  // namespace
}  // namespace posefair::testing
