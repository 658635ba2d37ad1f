// Bearer-token authentication of calls: the tokens of --auth_token_file, compared with the
// `authorization: Bearer ...` metadata of each call in constant time.
#ifndef POSEFAIR_SERVER_TOKEN_AUTHENTICATOR_H_
#define POSEFAIR_SERVER_TOKEN_AUTHENTICATOR_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "grpcpp/grpcpp.h"

namespace posefair {

class TokenAuthenticator {
 public:
  // One token per line (several, so a new token can be rolled out before the old one is
  // dropped); blank lines and lines starting with '#' are skipped. InvalidArgument when the
  // file cannot be read or holds no token.
  static absl::StatusOr<TokenAuthenticator> FromFile(const std::string& path);
  explicit TokenAuthenticator(std::vector<std::string> tokens) : tokens_(std::move(tokens)) {}

  // OK, or UNAUTHENTICATED (missing or wrong token; the message does not say which token is
  // near). Every configured token is compared in full, whatever matches, so the time taken
  // tells nothing about the token.
  grpc::Status Check(const grpc::ServerContextBase& context) const;

 private:
  std::vector<std::string> tokens_;
};

}  // namespace posefair

#endif  // POSEFAIR_SERVER_TOKEN_AUTHENTICATOR_H_
