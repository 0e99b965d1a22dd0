# SPDX-License-Identifier: Apache-2.0
"""
ROS-free structural dynamics: substructures, reduction, coupling and FRFs.

Symbols follow the paper (M, C, K, B, L, Phi_c, Gamma, ...), SI units
throughout: m, rad, kg, kg m^2, N, N m, N/m, N s/m, Hz.
"""
