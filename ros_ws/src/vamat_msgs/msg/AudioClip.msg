# A clip of PCM audio, e.g. the sound of one impact recorded by a microphone.

std_msgs/Header header   # stamp: the start of the clip; frame_id: the microphone frame
uint32 sample_rate       # samples per second and channel, Hz (44100 for the simulator)
uint16 channels          # number of interleaved channels (1 = mono)
float32[] samples        # interleaved samples, dimensionless, in [-1, 1]
