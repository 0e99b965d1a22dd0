# SPDX-License-Identifier: Apache-2.0
"""
Everything the product writes to disk goes through here.

:mod:`~vibtx_ros.files.outputs` (check, lock, write aside, rename: never destroy what the
user had), :mod:`~vibtx_ros.files.jsonio` (strict JSON) and :mod:`~vibtx_ros.files.slug`
(file names from channel names). Foundation: they import only the top-level foundation
modules (errors, interrupt); every layer may import them.
"""
