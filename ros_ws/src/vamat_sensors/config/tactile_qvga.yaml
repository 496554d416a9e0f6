# The real DIGIT's QVGA stream instead of TACTO's 120 x 160 render: 320 x 240 pixels, i.e. 240 wide
# x 320 high in the gel's portrait frame, over the same 20 mm x 30 mm gel. Half the pixel pitch
# (0.083 x 0.094 mm), so finer relief shows (bisque, textured plastic, the lay of brushed steel);
# a probe takes about four times as long. Lay it over tactile.yaml: in a cell config,
#   parameters: [vamat_sensors/tactile.yaml, vamat_sensors/tactile_qvga.yaml]
# or on the command line: python3 scripts/run_cell.py --set tactile.image_width=240 --set tactile.image_height=320
tactile:
  ros__parameters:
    image_width: 240               # pixels
    image_height: 320              # pixels
