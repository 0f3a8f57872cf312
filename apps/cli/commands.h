// The bvhforge subcommands.
#pragma once

#include "cli/args.h"

namespace bvhforge::cli {

int run_render(Args& args);
int run_bench(Args& args);
int run_info(Args& args);
int run_overlaps(Args& args);

}  // namespace bvhforge::cli
