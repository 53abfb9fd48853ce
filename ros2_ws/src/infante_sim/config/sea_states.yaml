# Sea states by name: the significant wave height Hs [m] (its range and the value a run takes) and the
# peak period Tp [s] (its range and the most probable value), as the NATO sea-state table gives them for
# the open North Atlantic (reproduced in Fossen, Handbook of Marine Craft Hydrodynamics and Motion
# Control, 2nd ed., 2021, ch. 10). A run picks Hs and Tp inside the ranges; the defaults are the
# table's representative values. Units: m, s.
ss2: {hs_range_m: [0.1, 0.5], hs_m: 0.3, tp_range_s: [3.3, 12.8], tp_s: 7.5}
ss3: {hs_range_m: [0.5, 1.25], hs_m: 0.88, tp_range_s: [5.0, 14.8], tp_s: 7.5}
ss4: {hs_range_m: [1.25, 2.5], hs_m: 1.88, tp_range_s: [6.1, 15.2], tp_s: 8.8}
ss5: {hs_range_m: [2.5, 4.0], hs_m: 3.25, tp_range_s: [8.3, 15.5], tp_s: 9.7}
ss6: {hs_range_m: [4.0, 6.0], hs_m: 5.0, tp_range_s: [9.8, 16.2], tp_s: 12.4}
