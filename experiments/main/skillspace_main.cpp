// The `skillspace` command line: see experiments/cli.h.
#include "experiments/cli.h"

int main(int argc, char** argv) { return skillspace::experiments::runCli(argc, argv); }
