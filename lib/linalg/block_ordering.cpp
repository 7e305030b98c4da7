#include "linalg/block_ordering.hpp"

#include <cholmod.h>

#include <cstddef>

namespace jamvib::detail {

std::vector<int> nested_dissection_order(int blocks, const std::vector<int>& start, const std::vector<int>& rows) {
    cholmod_common common;
    cholmod_start(&common);
    common.print = 0;
    cholmod_sparse g{};
    g.nrow = g.ncol = std::size_t(blocks);
    g.nzmax = rows.size();
    g.p = const_cast<int*>(start.data());
    g.i = const_cast<int*>(rows.data());
    g.stype = -1;  // the lower triangle stands for the symmetric graph
    g.itype = CHOLMOD_INT;
    g.xtype = CHOLMOD_PATTERN;
    g.dtype = CHOLMOD_DOUBLE;
    g.sorted = 1;
    g.packed = 1;
    std::vector<int> order(static_cast<std::size_t>(blocks));
    const bool ok = blocks == 0 || cholmod_metis(&g, nullptr, 0, 1, order.data(), &common);
    cholmod_finish(&common);
    if (!ok) order.clear();
    return order;
}

std::vector<int> unknowns_of_blocks(const std::vector<int>& block_order) {
    std::vector<int> order(2 * block_order.size());
    for (std::size_t k = 0; k < block_order.size(); ++k) {
        order[2 * k] = 2 * block_order[k];
        order[2 * k + 1] = 2 * block_order[k] + 1;
    }
    return order;
}

}  // namespace jamvib::detail
