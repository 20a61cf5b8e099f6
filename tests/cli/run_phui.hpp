#pragma once
// run_phui: the built `phui` binary run with arguments and shell redirections (default:
// stderr into the output), its output and exit status collected (for the CLI tests).
#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace phui_cli_test {

struct Cmd {
  int exit_status = -1;
  std::string out;
};

inline Cmd run_phui(const std::string& args, const std::string& redirections = "2>&1") {
  const std::string command = std::string("\"") + PHUI_BINARY_DIR + "/phui\" " + args + " " + redirections;
  Cmd c;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return c;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, pipe)) c.out += buf;
  const int status = ::pclose(pipe);
  c.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return c;
}

}  // namespace phui_cli_test
