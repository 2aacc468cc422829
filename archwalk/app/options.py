"""Viewer (window) options (shared by the CLI flags, the panel and the settings file)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ViewerOptions:
    """Window and input behaviour.

    width, height:              initial window size in pixels.  Default 1280 x 720.
    mouse_sensitivity_deg_px:   degrees of turn per pixel of mouse motion.  Default 0.12.
    invert_y:                   moving the mouse up looks down.  Default False.
    vsync:                      wait for the display's refresh.  Default True.
    fullscreen:                 open full-screen on the primary monitor.  Default False.
    """

    width: int = 1280
    height: int = 720
    mouse_sensitivity_deg_px: float = 0.12
    invert_y: bool = False
    vsync: bool = True
    fullscreen: bool = False
