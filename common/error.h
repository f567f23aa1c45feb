#pragma once
#include <stdexcept>
#include <string>

namespace hhadp {

// A user error: a bad scenario, config, schedule, table file or command line.
// The CLI prints what() as one line on stderr and exits with code 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A precondition a caller (not a user) broke: a programming error.
#define HHADP_CHECK(cond, msg)                                                      \
  do {                                                                              \
    if (!(cond))                                                                    \
      throw std::logic_error(std::string(__FILE__ ":") + std::to_string(__LINE__) + \
                             ": check failed: " #cond ": " + (msg));                \
  } while (0)

}  // namespace hhadp
