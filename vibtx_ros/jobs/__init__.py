# SPDX-License-Identifier: Apache-2.0
"""
Use-cases under the CLI and the nodes: one module per use-case.

Plain functions taking typed inputs and returning typed results; no rclpy, no argparse,
no printing. Commands and nodes import jobs; jobs import the engines (dynamics, signal,
analysis, updating, report writers), never commands or nodes.
"""
