// shim_message.h: the one-line failure message of the C++ shims (OpenImageIO
// and VTK). Header-only: each plugin is its own shared library.
#ifndef COG_SHIM_MESSAGE_H
#define COG_SHIM_MESSAGE_H

#include "cogmesh.h"

#include <cstdio>
#include <string>

namespace cog_shim {

// Writes msg into ctx->message as one line (the libraries' own messages
// may hold line breaks) and returns s.
inline cog_status fail(cog_context *ctx, cog_status s, const std::string &msg)
{
    std::string line = msg;
    for (char &c : line)
        if (c == '\n' || c == '\r')
            c = ' ';
    while (!line.empty() && line.back() == ' ')
        line.pop_back();
    if (ctx)
        std::snprintf(ctx->message, sizeof ctx->message, "%s", line.c_str());
    return s;
}

} // namespace cog_shim

#endif
