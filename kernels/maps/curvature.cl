/* Signed mean curvature of the surface z = scale * h (pixels), see heightnorm/maps/curvature.py.
 *
 * Central differences over the 3x3 neighbourhood (the edge rule supplies pixels beyond the
 * border):
 *     zx = (z[x+1] - z[x-1]) / 2,   zxx = z[x+1] - 2 z + z[x-1],   (zy, zyy likewise)
 *     zxy = (z[x+1, y+1] - z[x+1, y-1] - z[x-1, y+1] + z[x-1, y-1]) / 4
 *     H = -((1 + zy^2) zxx - 2 zx zy zxy + (1 + zx^2) zyy) / (2 (1 + zx^2 + zy^2)^(3/2))
 * positive on bumps: 1/R at the top of a sphere of radius R pixels. Mirroring the rows (the
 * image's y points down) changes neither H nor its sign.
 */
#include "common.h"

__kernel void mean_curvature(__global const float *h, __global float *out, int width,
                             int height, int edge, float scale)
{
    int x = (int)get_global_id(0), y = (int)get_global_id(1);
    if (x < width && y < height) {
        int xl = edge_index(x - 1, width, edge), xr = edge_index(x + 1, width, edge);
        int yu = edge_index(y - 1, height, edge), yd = edge_index(y + 1, height, edge);
        __global const float *up = h + yu * width, *row = h + y * width, *down = h + yd * width;
        float c = row[x];
        float zx = 0.5f * scale * (row[xr] - row[xl]);
        float zy = 0.5f * scale * (down[x] - up[x]);
        float zxx = scale * ((row[xr] - c) + (row[xl] - c));
        float zyy = scale * ((down[x] - c) + (up[x] - c));
        float zxy = 0.25f * scale * ((down[xr] - up[xr]) - (down[xl] - up[xl]));
        float g2 = 1.0f + zx * zx + zy * zy;
        float num = (1.0f + zy * zy) * zxx - 2.0f * zx * zy * zxy + (1.0f + zx * zx) * zyy;
        out[y * width + x] = -num / (2.0f * g2 * sqrt(g2));
    }
}
