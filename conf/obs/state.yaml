# Motor stream only: joint angles and velocities, touch, hand–affordance distances. Fast on CPU.
name: state
visual: false
image_size: 64
