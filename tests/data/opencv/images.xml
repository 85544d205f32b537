<?xml version="1.0"?>
<opencv_storage>
<images>
  a.exr b.exr c.exr d.exr</images>
</opencv_storage>
