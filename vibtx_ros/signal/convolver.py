# SPDX-License-Identifier: Apache-2.0
"""
Streaming convolution by its first name: the block convolver and the zero-latency one.

:class:`StreamingConvolver` (uniformly partitioned overlap-save, outputs a block at a
time, up to ``block - 1`` samples late) is defined in
:mod:`vibtx_ros.signal.streaming_convolver`; :class:`ZeroLatencyConvolver` and
:class:`ZeroLatencyBank` (an output with every row) in :mod:`vibtx_ros.signal.zero_latency`.
This module re-exports the three so ``from vibtx_ros.signal.convolver import ...`` keeps
working. The private settings (``_VECDOT``, ``_MAX_BATCH_VALUES``, ``_pocketfft``) are read
where they are defined: a test that monkeypatches one patches that module, not this one.
"""

from vibtx_ros.signal.streaming_convolver import StreamingConvolver
from vibtx_ros.signal.zero_latency import ZeroLatencyBank, ZeroLatencyConvolver

__all__ = ['StreamingConvolver', 'ZeroLatencyBank', 'ZeroLatencyConvolver']
