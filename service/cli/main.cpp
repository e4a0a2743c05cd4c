#include "commands.hpp"
#include "common/memory.hpp"

int main(int argc, char** argv) {
  cumulus::keepLargeAllocationsInTheHeap();  // a speed setting only: the CLI works the same without it
  std::vector<std::string> args(argv + 1, argv + argc);
  return cumulus::cli::run(args);
}
