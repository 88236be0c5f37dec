// The case factory over the families (cases_elementwise.cpp, cases_slerp.cpp, cases_align.cpp).
#include "lib/cases.hpp"

#include <map>
#include <stdexcept>

#include "bench_lib.hpp"
#include "catalog/catalog.hpp"

namespace quatvk::bench {

bool isGroupOp(const std::string& op) {
    return op == "align_groups" || op == "align_groups_ragged" || op == "mean_groups" || op == "align_ransac" ||
           op == "align_irls";
}

double bytesPerItem(const std::string& op) {
    if (const catalog::Entry* e = catalog::find(op)) return e->bench ? e->bytesPerItem() : 0;
    static const std::map<std::string, double> b = {{"slerp", 52},
                                                    {"nlerp", 52},
                                                    {"tracks", 20},
                                                    {"tracks_step", 24},
                                                    {"tracks_cubicspline", 24},
                                                    {"tracks_spline", 48},
                                                    {"align", 24},
                                                    {"align_groups", 24 * 16},
                                                    {"align_groups_ragged", 0},
                                                    {"align_irls", 24 * 16},
                                                    {"mean", 16},
                                                    {"mean_groups", 16 * 16},
                                                    {"skin_lbs", 56},
                                                    {"skin_dqs", 56}};
    auto it = b.find(op);
    return it == b.end() ? 0 : it->second;
}

Case makeCase(const std::string& op, Context& ctx, std::size_t n) {
    Case c;
    if (elementwiseCase(op, ctx, n, c) || slerpCase(op, ctx, n, c) || alignCase(op, ctx, n, c) ||
        ransacCase(op, ctx, n, c) || alignIrlsCase(op, ctx, n, c) || skinCase(op, ctx, n, c))
        return c;
    throw std::invalid_argument("unknown op '" + op + "'");
}

const std::vector<std::string>& allOps() {
    static const std::vector<std::string> ops = [] {
        std::vector<std::string> v = elementwiseOps();
        for (const auto* family : {&slerpOps(), &alignOps(), &alignIrlsOps()})
            v.insert(v.end(), family->begin(), family->end());
        v.push_back("align_ransac");
        v.insert(v.end(), skinOps().begin(), skinOps().end());
        return v;
    }();
    return ops;
}

}  // namespace quatvk::bench
