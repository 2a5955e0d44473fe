"""MushroomRL environments of hiqarl: the Go1 locomotion and navigation tasks; importing the
package registers the Gymnasium environment ``hiqarl/Go1Locomotion-v0``
(:class:`environments.locomotion_gymnasium.Go1LocomotionEnv`)."""
import gymnasium

if "hiqarl/Go1Locomotion-v0" not in gymnasium.registry:
    gymnasium.register(id="hiqarl/Go1Locomotion-v0",
                       entry_point="environments.locomotion_gymnasium:Go1LocomotionEnv")
