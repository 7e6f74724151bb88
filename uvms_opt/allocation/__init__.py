"""Thruster and joint-torque allocation: the contract and the pseudo-inverse of (32)."""

from .base import AllocationResult, Allocator
from .pseudo_inverse import PseudoInverseAllocator

__all__ = ["AllocationResult", "Allocator", "PseudoInverseAllocator"]
