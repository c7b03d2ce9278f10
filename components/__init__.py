"""The component library: ports, fingers, soft tips, objects, the blind-grasp controller, assembly."""
if __name__ != "blindgrasp.components":
    raise ImportError("import this package as blindgrasp.components (install the project: make test), "
                      "not from the source folder: a second copy of its classes would not be "
                      "the installed ones")
from .controller import BlindGraspController
from .controller3d import BlindGraspController3D
from .errors import InitializationError, ModelError
from .finger import PlanarFinger
from .knowledge import GraspController
from .ports import Frame2D, Frame3D, JointSensorInput, JointSensorOutput, JointTorqueInput, JointTorqueOutput
from .rigid_object import RigidObject2D
from .soft_tip import SoftTip
from .sources import ConstantTorque, FreeFrame
from .system import FlatSystem, System

COMPONENT_TYPES = {cls.type_name: cls for cls in (PlanarFinger, SoftTip, RigidObject2D,
                                                   BlindGraspController, ConstantTorque, FreeFrame)}

__all__ = ["BlindGraspController", "ConstantTorque", "COMPONENT_TYPES", "FlatSystem", "FreeFrame",
           "Frame2D", "Frame3D", "InitializationError", "JointSensorInput", "JointSensorOutput", "JointTorqueInput",
           "JointTorqueOutput", "ModelError", "PlanarFinger", "RigidObject2D", "SoftTip", "System"]
__all__ += ["BlindGraspController3D", "GraspController"]
