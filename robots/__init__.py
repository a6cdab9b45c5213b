"""URDF files shipped with stickslip (installed as the package ``stickslip.robots``)."""
