/* Shared by the AO kernels (maps/ao.cl, maps/ao_hull.cl): the odd minimax polynomial of atan on
 * [-1, 1], error below 1e-5 rad, at t (|t| <= 1) with t2 = t * t; float or floatN. The kernels
 * take atan(x) = +-pi/2 - atan(1/x) for |x| > 1 (PoCL's atan() is a slow library call). */
#ifndef HEIGHTNORM_HORIZON_H
#define HEIGHTNORM_HORIZON_H
#define HN_ATAN_POLY(t, t2)                                                                     \
    ((((((-0.01172120f * (t2) + 0.05265332f) * (t2) - 0.11643287f) * (t2) + 0.19354346f)        \
       * (t2) - 0.33262347f) * (t2) + 0.99997726f) * (t))
#endif
