# One sensory sample of an episode, with where it was taken.
# Exactly one of image or audio holds data: image for vision and touch, audio for audio.

string MODALITY_VISION=vision
string MODALITY_TOUCH=touch
string MODALITY_AUDIO=audio

std_msgs/Header header          # stamp: when the sample was taken; frame_id: the object frame
string episode_id               # the episode this sample belongs to
uint32 index                    # index of the sample within its episode and modality, from 0
string modality                 # MODALITY_VISION, MODALITY_TOUCH or MODALITY_AUDIO
string strategy                 # sampling strategy that chose where: "attention" or "random"
geometry_msgs/Pose pose         # vision: the camera optical frame in the object frame, m
geometry_msgs/Point point       # touch, audio: the probed surface point, m, object frame
geometry_msgs/Vector3 direction # touch, audio: unit approach direction, object frame
float64 force_n                 # touch, audio: probing force, N (0 for vision)
sensor_msgs/Image image         # vision: rgb8 colour image; touch: rgb8 tactile image
AudioClip audio                 # audio: the impact sound
