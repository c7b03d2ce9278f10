"""The component library: ports, fingers, soft tips, objects, the blind-grasp controller, assembly."""
if __name__ != "blindgrasp.components":
    raise ImportError("import this package as blindgrasp.components (install the project: make test), "
                      "not from the source folder: a second copy of its classes would not be "
                      "the installed ones")
from .controller import BlindGraspController
from .errors import InitializationError, ModelError
from .finger import PlanarFinger
from .ports import Frame2D, Frame3D, JointSensorInput, JointSensorOutput, JointTorqueInput, JointTorqueOutput
from .rigid_object import RigidObject2D
from .soft_tip import SoftTip
from .soft_tip3d import SoftTip3D
from .sources import ConstantTorque, FreeFrame
from .system import FlatSystem, System
from .rigid_object3d import RigidObject3D
from .sources import FreeFrame3D
from .spatial_finger import SpatialFinger

COMPONENT_TYPES = {cls.type_name: cls for cls in (PlanarFinger, SoftTip, RigidObject2D,
                                                   BlindGraspController, ConstantTorque, FreeFrame,
                                                   SoftTip3D)}

COMPONENT_TYPES.update({cls.type_name: cls for cls in (SpatialFinger, RigidObject3D, FreeFrame3D)})   # 3-D bodies

__all__ = ["BlindGraspController", "ConstantTorque", "COMPONENT_TYPES", "FlatSystem", "FreeFrame",
           "Frame2D", "Frame3D", "InitializationError", "JointSensorInput", "JointSensorOutput", "JointTorqueInput",
           "JointTorqueOutput", "ModelError", "PlanarFinger", "RigidObject2D", "SoftTip", "SoftTip3D", "System"]
