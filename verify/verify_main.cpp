// verify: not implemented yet (see the open issue). Prints --help, and otherwise says so and exits 2.
#include <CLI/CLI.hpp>

#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"qsfv verify — not available yet in this version"};
  app.allow_extras();
  CLI11_PARSE(app, argc, argv);
  std::cerr << "verify: not available yet in this version of qsfv\n";
  return 2;
}
