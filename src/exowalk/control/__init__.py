"""Joint controllers behind one small protocol (see ``exowalk.control.base``)."""

from exowalk.control.base import Controller

__all__ = ["Controller"]
