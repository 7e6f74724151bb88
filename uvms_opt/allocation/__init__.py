"""Thruster and joint-torque allocation: the contract, the pseudo-inverse of (32), the QP."""

from .base import AllocationResult, Allocator
from .faults import Fault, FaultMask
from .pseudo_inverse import PseudoInverseAllocator
from .qp import QPAllocator

__all__ = [
    "AllocationResult",
    "Allocator",
    "Fault",
    "FaultMask",
    "PseudoInverseAllocator",
    "QPAllocator",
]
