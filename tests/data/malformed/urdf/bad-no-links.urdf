<?xml version="1.0"?>
<robot name="fuzz">

</robot>
