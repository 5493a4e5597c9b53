// image_compare: error of images against a reference (common/image/metrics.h), for the lens
// cache figures of docs/BENCHMARKS.md:
//   build/bin/image_compare REFERENCE.exr IMAGE.exr [IMAGE.exr ...]
// prints one line per image: RMSE, relMSE (eps 1e-2) and the mean of each.
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "common/config/cli.h"
#include "common/image/image_io.h"
#include "common/image/metrics.h"

int main(int argc, char** argv) {
    using namespace lensbake;
    CLI::App app{"image_compare: RMSE and relMSE of images against a reference"};
    std::string reference_path;
    std::vector<std::string> image_paths;
    app.add_option("reference", reference_path, "reference image (.exr or .pfm)")->required();
    app.add_option("images", image_paths, "images to compare (.exr or .pfm)")->required();
    if (const auto done = lensbake::config::parse_command_line(app, argc, argv, "image_compare"))
        return *done;

    const auto reference = image::read_image(reference_path);
    if (!reference) {
        fmt::print(stderr, "image_compare: {}\n", reference.error());
        return 1;
    }
    const auto ref_mean = image::mean(*reference);
    if (!ref_mean) {
        fmt::print(stderr, "image_compare: {}: {}\n", reference_path, ref_mean.error());
        return 1;
    }
    fmt::print("reference {}: mean ({:.5f}, {:.5f}, {:.5f})\n", reference_path, ref_mean->r,
               ref_mean->g, ref_mean->b);
    for (const std::string& path : image_paths) {
        const auto im = image::read_image(path);
        if (!im) {
            fmt::print(stderr, "image_compare: {}\n", im.error());
            return 1;
        }
        const auto rmse = image::rmse(*im, *reference);
        const auto relmse = image::relmse(*im, *reference);
        const auto m = image::mean(*im);
        if (!rmse || !relmse || !m) {
            fmt::print(stderr, "image_compare: {}: {}\n", path,
                       !rmse     ? rmse.error()
                       : !relmse ? relmse.error()
                                 : m.error());
            return 1;
        }
        fmt::print("{}: rmse {:.6f} relmse {:.6f} mean ({:.5f}, {:.5f}, {:.5f})\n", path, *rmse,
                   *relmse, m->r, m->g, m->b);
    }
    return 0;
}
