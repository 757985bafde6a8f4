<mujoco model="strawpush_franka_cluster">
  <compiler angle="radian"/>

  <option timestep="0.00555556" tolerance="1e-06" integrator="implicitfast" cone="elliptic" iterations="50">
    <flag autoreset="disable"/>
  </option>

  <size nkey="1"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0" offsamples="0" numslices="8" numstacks="4"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <default>
    <default class="/"/>
  </default>

  <asset>
    <texture type="2d" colorspace="auto" name="grid" class="/" builtin="checker" rgb1="0.82 0.82 0.8" rgb2="0.7 0.7 0.68" width="256" height="256"/>
    <material name="grid" class="/" texture="grid" texrepeat="8 8"/>
    <mesh name="finger_back_mesh" class="/" vertex="0.012 -0.003 -0.024 0.012 -0.0003 -0.024 0.012 -0.003 0.024 0.012 -0.0003 0.024 0.062 -0.003 -0.003 0.062 -0.0003 -0.003 0.062 -0.003 0.003 0.062 -0.0003 0.003"/>
    <mesh name="membrane_mesh" class="/" vertex="0.012 0 -0.024 0.012 0.00498988 -0.0234755 0.012 0.00976168 -0.0219251 0.012 0.0141068 -0.0194164 0.012 0.0178355 -0.0160591 0.012 0.0207846 -0.012 0.012 0.0228254 -0.00741641 0.012 0.0238685 -0.00250868 0.012 0.0238685 0.00250868 0.012 0.0228254 0.00741641 0.012 0.0207846 0.012 0.012 0.0178355 0.0160591 0.012 0.0141068 0.0194164 0.012 0.00976168 0.0219251 0.012 0.00498988 0.0234755 0.012 0 0.024 0.0165455 0 -0.0220909 0.0165455 0.00459296 -0.0216082 0.0165455 0.00898518 -0.0201811 0.0165455 0.0129847 -0.0178719 0.0165455 0.0164167 -0.0147817 0.0165455 0.0191313 -0.0110455 0.0165455 0.0210097 -0.00682647 0.0165455 0.0219699 -0.00230913 0.0165455 0.0219699 0.00230913 0.0165455 0.0210097 0.00682647 0.0165455 0.0191313 0.0110455 0.0165455 0.0164167 0.0147817 0.0165455 0.0129847 0.0178719 0.0165455 0.00898518 0.0201811 0.0165455 0.00459296 0.0216082 0.0165455 0 0.0220909 0.0210909 0 -0.0201818 0.0210909 0.00419604 -0.0197408 0.0210909 0.00820868 -0.018437 0.0210909 0.0118626 -0.0163274 0.0210909 0.014998 -0.0135043 0.0210909 0.017478 -0.0100909 0.0210909 0.019194 -0.00623652 0.0210909 0.0200713 -0.00210957 0.0210909 0.0200713 0.00210957 0.0210909 0.019194 0.00623652 0.0210909 0.017478 0.0100909 0.0210909 0.014998 0.0135043 0.0210909 0.0118626 0.0163274 0.0210909 0.00820868 0.018437 0.0210909 0.00419604 0.0197408 0.0210909 0 0.0201818 0.0256364 0 -0.0182727 0.0256364 0.00379911 -0.0178734 0.0256364 0.00743219 -0.016693 0.0256364 0.0107404 -0.0147829 0.0256364 0.0135793 -0.0122268 0.0256364 0.0158246 -0.00913636 0.0256364 0.0173784 -0.00564658 0.0256364 0.0181726 -0.00191002 0.0256364 0.0181726 0.00191002 0.0256364 0.0173784 0.00564658 0.0256364 0.0158246 0.00913636 0.0256364 0.0135793 0.0122268 0.0256364 0.0107404 0.0147829 0.0256364 0.00743219 0.016693 0.0256364 0.00379911 0.0178734 0.0256364 0 0.0182727 0.0301818 0 -0.0163636 0.0301818 0.00340219 -0.0160061 0.0301818 0.00665569 -0.0149489 0.0301818 0.0096183 -0.0132385 0.0301818 0.0121606 -0.0109494 0.0301818 0.0141713 -0.00818182 0.0301818 0.0155627 -0.00505664 0.0301818 0.016274 -0.00171047 0.0301818 0.016274 0.00171047 0.0301818 0.0155627 0.00505664 0.0301818 0.0141713 0.00818182 0.0301818 0.0121606 0.0109494 0.0301818 0.0096183 0.0132385 0.0301818 0.00665569 0.0149489 0.0301818 0.00340219 0.0160061 0.0301818 0 0.0163636 0.0347273 0 -0.0144545 0.0347273 0.00300527 -0.0141387 0.0347273 0.00587919 -0.0132049 0.0347273 0.00849617 -0.011694 0.0347273 0.0107418 -0.00967198 0.0347273 0.012518 -0.00722727 0.0347273 0.0137471 -0.0044667 0.0347273 0.0143754 -0.00151091 0.0347273 0.0143754 0.00151091 0.0347273 0.0137471 0.0044667 0.0347273 0.012518 0.00722727 0.0347273 0.0107418 0.00967198 0.0347273 0.00849617 0.011694 0.0347273 0.00587919 0.0132049 0.0347273 0.00300527 0.0141387 0.0347273 0 0.0144545 0.0392727 0 -0.0125455 0.0392727 0.00260835 -0.0122713 0.0392727 0.0051027 -0.0114608 0.0392727 0.00737403 -0.0101495 0.0392727 0.00932309 -0.00839455 0.0392727 0.0108647 -0.00627273 0.0392727 0.0119314 -0.00387676 0.0392727 0.0124767 -0.00131136 0.0392727 0.0124767 0.00131136 0.0392727 0.0119314 0.00387676 0.0392727 0.0108647 0.00627273 0.0392727 0.00932309 0.00839455 0.0392727 0.00737403 0.0101495 0.0392727 0.0051027 0.0114608 0.0392727 0.00260835 0.0122713 0.0392727 0 0.0125455 0.0438182 0 -0.0106364 0.0438182 0.00221142 -0.0104039 0.0438182 0.0043262 -0.0097168 0.0438182 0.0062519 -0.008605 0.0438182 0.00790436 -0.00711712 0.0438182 0.00921136 -0.00531818 0.0438182 0.0101158 -0.00328682 0.0438182 0.0105781 -0.0011118 0.0438182 0.0105781 0.0011118 0.0438182 0.0101158 0.00328682 0.0438182 0.00921136 0.00531818 0.0438182 0.00790436 0.00711712 0.0438182 0.0062519 0.008605 0.0438182 0.0043262 0.0097168 0.0438182 0.00221142 0.0104039 0.0438182 0 0.0106364 0.0483636 0 -0.00872727 0.0483636 0.0018145 -0.00853656 0.0483636 0.0035497 -0.00797276 0.0483636 0.00512976 -0.00706051 0.0483636 0.00648563 -0.00583969 0.0483636 0.00755804 -0.00436364 0.0483636 0.00830013 -0.00269688 0.0483636 0.00867946 -0.000912248 0.0483636 0.00867946 0.000912248 0.0483636 0.00830013 0.00269688 0.0483636 0.00755804 0.00436364 0.0483636 0.00648563 0.00583969 0.0483636 0.00512976 0.00706051 0.0483636 0.0035497 0.00797276 0.0483636 0.0018145 0.00853656 0.0483636 0 0.00872727 0.0529091 0 -0.00681818 0.0529091 0.00141758 -0.00666919 0.0529091 0.0027732 -0.00622872 0.0529091 0.00400763 -0.00551602 0.0529091 0.0050669 -0.00456225 0.0529091 0.00590472 -0.00340909 0.0529091 0.00648448 -0.00210693 0.0529091 0.00678083 -0.000712694 0.0529091 0.00678083 0.000712694 0.0529091 0.00648448 0.00210693 0.0529091 0.00590472 0.00340909 0.0529091 0.0050669 0.00456225 0.0529091 0.00400763 0.00551602 0.0529091 0.0027732 0.00622872 0.0529091 0.00141758 0.00666919 0.0529091 0 0.00681818 0.0574545 0 -0.00490909 0.0574545 0.00102066 -0.00480182 0.0574545 0.00199671 -0.00448468 0.0574545 0.00288549 -0.00397154 0.0574545 0.00364817 -0.00328482 0.0574545 0.0042514 -0.00245455 0.0574545 0.00466882 -0.00151699 0.0574545 0.0048822 -0.00051314 0.0574545 0.0048822 0.00051314 0.0574545 0.00466882 0.00151699 0.0574545 0.0042514 0.00245455 0.0574545 0.00364817 0.00328482 0.0574545 0.00288549 0.00397154 0.0574545 0.00199671 0.00448468 0.0574545 0.00102066 0.00480182 0.0574545 0 0.00490909 0.062 0 -0.003 0.062 0.000623735 -0.00293444 0.062 0.00122021 -0.00274064 0.062 0.00176336 -0.00242705 0.062 0.00222943 -0.00200739 0.062 0.00259808 -0.0015 0.062 0.00285317 -0.000927051 0.062 0.00298357 -0.000313585 0.062 0.00298357 0.000313585 0.062 0.00285317 0.000927051 0.062 0.00259808 0.0015 0.062 0.00222943 0.00200739 0.062 0.00176336 0.00242705 0.062 0.00122021 0.00274064 0.062 0.000623735 0.00293444 0.062 0 0.003" face="0 16 1 1 16 17 1 17 2 2 17 18 2 18 3 3 18 19 3 19 4 4 19 20 4 20 5 5 20 21 5 21 6 6 21 22 6 22 7 7 22 23 7 23 8 8 23 24 8 24 9 9 24 25 9 25 10 10 25 26 10 26 11 11 26 27 11 27 12 12 27 28 12 28 13 13 28 29 13 29 14 14 29 30 14 30 15 15 30 31 16 32 17 17 32 33 17 33 18 18 33 34 18 34 19 19 34 35 19 35 20 20 35 36 20 36 21 21 36 37 21 37 22 22 37 38 22 38 23 23 38 39 23 39 24 24 39 40 24 40 25 25 40 41 25 41 26 26 41 42 26 42 27 27 42 43 27 43 28 28 43 44 28 44 29 29 44 45 29 45 30 30 45 46 30 46 31 31 46 47 32 48 33 33 48 49 33 49 34 34 49 50 34 50 35 35 50 51 35 51 36 36 51 52 36 52 37 37 52 53 37 53 38 38 53 54 38 54 39 39 54 55 39 55 40 40 55 56 40 56 41 41 56 57 41 57 42 42 57 58 42 58 43 43 58 59 43 59 44 44 59 60 44 60 45 45 60 61 45 61 46 46 61 62 46 62 47 47 62 63 48 64 49 49 64 65 49 65 50 50 65 66 50 66 51 51 66 67 51 67 52 52 67 68 52 68 53 53 68 69 53 69 54 54 69 70 54 70 55 55 70 71 55 71 56 56 71 72 56 72 57 57 72 73 57 73 58 58 73 74 58 74 59 59 74 75 59 75 60 60 75 76 60 76 61 61 76 77 61 77 62 62 77 78 62 78 63 63 78 79 64 80 65 65 80 81 65 81 66 66 81 82 66 82 67 67 82 83 67 83 68 68 83 84 68 84 69 69 84 85 69 85 70 70 85 86 70 86 71 71 86 87 71 87 72 72 87 88 72 88 73 73 88 89 73 89 74 74 89 90 74 90 75 75 90 91 75 91 76 76 91 92 76 92 77 77 92 93 77 93 78 78 93 94 78 94 79 79 94 95 80 96 81 81 96 97 81 97 82 82 97 98 82 98 83 83 98 99 83 99 84 84 99 100 84 100 85 85 100 101 85 101 86 86 101 102 86 102 87 87 102 103 87 103 88 88 103 104 88 104 89 89 104 105 89 105 90 90 105 106 90 106 91 91 106 107 91 107 92 92 107 108 92 108 93 93 108 109 93 109 94 94 109 110 94 110 95 95 110 111 96 112 97 97 112 113 97 113 98 98 113 114 98 114 99 99 114 115 99 115 100 100 115 116 100 116 101 101 116 117 101 117 102 102 117 118 102 118 103 103 118 119 103 119 104 104 119 120 104 120 105 105 120 121 105 121 106 106 121 122 106 122 107 107 122 123 107 123 108 108 123 124 108 124 109 109 124 125 109 125 110 110 125 126 110 126 111 111 126 127 112 128 113 113 128 129 113 129 114 114 129 130 114 130 115 115 130 131 115 131 116 116 131 132 116 132 117 117 132 133 117 133 118 118 133 134 118 134 119 119 134 135 119 135 120 120 135 136 120 136 121 121 136 137 121 137 122 122 137 138 122 138 123 123 138 139 123 139 124 124 139 140 124 140 125 125 140 141 125 141 126 126 141 142 126 142 127 127 142 143 128 144 129 129 144 145 129 145 130 130 145 146 130 146 131 131 146 147 131 147 132 132 147 148 132 148 133 133 148 149 133 149 134 134 149 150 134 150 135 135 150 151 135 151 136 136 151 152 136 152 137 137 152 153 137 153 138 138 153 154 138 154 139 139 154 155 139 155 140 140 155 156 140 156 141 141 156 157 141 157 142 142 157 158 142 158 143 143 158 159 144 160 145 145 160 161 145 161 146 146 161 162 146 162 147 147 162 163 147 163 148 148 163 164 148 164 149 149 164 165 149 165 150 150 165 166 150 166 151 151 166 167 151 167 152 152 167 168 152 168 153 153 168 169 153 169 154 154 169 170 154 170 155 155 170 171 155 171 156 156 171 172 156 172 157 157 172 173 157 173 158 158 173 174 158 174 159 159 174 175 160 176 161 161 176 177 161 177 162 162 177 178 162 178 163 163 178 179 163 179 164 164 179 180 164 180 165 165 180 181 165 181 166 166 181 182 166 182 167 167 182 183 167 183 168 168 183 184 168 184 169 169 184 185 169 185 170 170 185 186 170 186 171 171 186 187 171 187 172 172 187 188 172 188 173 173 188 189 173 189 174 174 189 190 174 190 175 175 190 191"/>
  </asset>

  <worldbody>
    <geom name="table" class="/" size="1.2 1.2 0.05" type="plane" contype="32" conaffinity="16" priority="1" solref="0.012" solimp="0.95 0.99" material="grid"/>
    <geom name="rig_post_l" class="/" size="0.01 0.01 0.245" pos="0.607 -0.35 0.245" type="box" contype="32" conaffinity="16" priority="1" solref="0.012" solimp="0.95 0.99" rgba="0.55 0.57 0.6 1"/>
    <geom name="rig_post_r" class="/" size="0.01 0.01 0.245" pos="0.607 0.35 0.245" type="box" contype="32" conaffinity="16" priority="1" solref="0.012" solimp="0.95 0.99" rgba="0.55 0.57 0.6 1"/>
    <geom name="gutter" class="/" size="0.06 0.36 0.015" pos="0.567 0 0.485" type="box" contype="32" conaffinity="16" priority="1" solref="0.012" solimp="0.95 0.99" rgba="0.2 0.35 0.25 1"/>
    <camera name="overview" class="/" quat="0.737833 0.505571 0.252786 0.368917" pos="1.05 -0.75 0.75"/>
    <camera name="closeup" class="/" quat="0.792219 0.546836 0.153861 0.222903" pos="0.6 -0.16 0.47"/>
    <light name="sun" class="/" castshadow="false" pos="0.5 -0.5 1.5" dir="0 0.287348 -0.957826"/>
    <body name="rig" pos="0.487 0 0.47">
      <body name="stem0_seg0" pos="0 0.0149 0">
        <joint name="stem0_j0x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
        <joint name="stem0_j0y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
        <geom name="stem0_g0" size="0.0012 0.01" pos="0 0 -0.01" type="capsule" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
        <body name="stem0_seg1" pos="0 0 -0.02">
          <joint name="stem0_j1x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
          <joint name="stem0_j1y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
          <geom name="stem0_g1" size="0.0012 0.01" pos="0 0 -0.01" type="capsule" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
          <body name="stem0_seg2" pos="0 0 -0.02">
            <joint name="stem0_j2x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
            <joint name="stem0_j2y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
            <geom name="stem0_g2" size="0.0012 0.01" pos="0 0 -0.01" type="capsule" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
            <geom name="stem0_knot2" size="0.00192" pos="0 0 -0.01" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
            <body name="stem0_seg3" pos="0 0 -0.02">
              <joint name="stem0_j3x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
              <joint name="stem0_j3y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
              <geom name="stem0_g3" size="0.0012 0.01" pos="0 0 -0.01" type="capsule" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
              <body name="stem0_seg4" pos="0 0 -0.02">
                <joint name="stem0_j4x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                <joint name="stem0_j4y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                <geom name="stem0_g4" size="0.0012 0.01" pos="0 0 -0.01" type="capsule" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                <body name="stem0_seg5" pos="0 0 -0.02">
                  <joint name="stem0_j5x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                  <joint name="stem0_j5y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                  <geom name="stem0_g5" size="0.0012 0.01" pos="0 0 -0.01" type="capsule" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                  <body name="stem0_seg6" pos="0 0 -0.02">
                    <joint name="stem0_j6x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                    <joint name="stem0_j6y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                    <geom name="stem0_g6" size="0.0012 0.01" pos="0 0 -0.01" type="capsule" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                    <geom name="stem0_knot6" size="0.00192" pos="0 0 -0.01" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
                    <body name="stem0_seg7" pos="0 0 -0.02">
                      <joint name="stem0_j7x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                      <joint name="stem0_j7y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                      <geom name="stem0_g7" size="0.0012 0.01" pos="0 0 -0.01" type="capsule" contype="260" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                      <body name="berry0" pos="0 0 -0.02">
                        <geom name="berry0_calyx" size="0.017 0.0012" pos="0 0 -0.004" type="cylinder" contype="260" conaffinity="1048066" group="3" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 0" mass="0.0005"/>
                        <geom name="berry0_calyx_visual" size="0.006 0.002" pos="0 0 -0.002" type="cylinder" contype="0" conaffinity="0" rgba="0.25 0.55 0.2 1" mass="0"/>
                        <geom name="berry0_sepal0" size="0.008 0.003 0.0004" pos="0.011 0 -0.004" quat="0.968912 0 0.247404 0" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry0_sepal1" size="0.008 0.003 0.0004" pos="0.00339919 0.0104616 -0.004" quat="0.783867 0.14542 0.200154 0.569512" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry0_sepal2" size="0.008 0.003 0.0004" pos="-0.00889919 0.00646564 -0.004" quat="0.29941 0.235295 0.076452 0.92149" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry0_sepal3" size="0.008 0.003 0.0004" pos="-0.00889919 -0.00646564 -0.004" quat="-0.29941 0.235295 -0.076452 0.92149" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry0_sepal4" size="0.008 0.003 0.0004" pos="0.00339919 -0.0104616 -0.004" quat="-0.783867 0.14542 -0.200154 0.569512" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry0_fruit" size="0.013 0.013 0.017" pos="0 0 -0.019" type="ellipsoid" contype="268" conaffinity="1048066" priority="-1" friction="0.12" solref="0.012" rgba="0.8 0.08 0.1 1" mass="0.025"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="stem1_seg0" pos="0.028 0.0469 0">
        <joint name="stem1_j0x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
        <joint name="stem1_j0y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
        <geom name="stem1_g0" size="0.0012 0.0085" pos="0 0 -0.0085" type="capsule" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
        <body name="stem1_seg1" pos="0 0 -0.017">
          <joint name="stem1_j1x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
          <joint name="stem1_j1y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
          <geom name="stem1_g1" size="0.0012 0.0085" pos="0 0 -0.0085" type="capsule" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
          <body name="stem1_seg2" pos="0 0 -0.017">
            <joint name="stem1_j2x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
            <joint name="stem1_j2y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
            <geom name="stem1_g2" size="0.0012 0.0085" pos="0 0 -0.0085" type="capsule" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
            <geom name="stem1_knot2" size="0.00192" pos="0 0 -0.0085" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
            <body name="stem1_seg3" pos="0 0 -0.017">
              <joint name="stem1_j3x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
              <joint name="stem1_j3y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
              <geom name="stem1_g3" size="0.0012 0.0085" pos="0 0 -0.0085" type="capsule" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
              <body name="stem1_seg4" pos="0 0 -0.017">
                <joint name="stem1_j4x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                <joint name="stem1_j4y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                <geom name="stem1_g4" size="0.0012 0.0085" pos="0 0 -0.0085" type="capsule" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                <body name="stem1_seg5" pos="0 0 -0.017">
                  <joint name="stem1_j5x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                  <joint name="stem1_j5y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                  <geom name="stem1_g5" size="0.0012 0.0085" pos="0 0 -0.0085" type="capsule" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                  <body name="stem1_seg6" pos="0 0 -0.017">
                    <joint name="stem1_j6x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                    <joint name="stem1_j6y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                    <geom name="stem1_g6" size="0.0012 0.0085" pos="0 0 -0.0085" type="capsule" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                    <geom name="stem1_knot6" size="0.00192" pos="0 0 -0.0085" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
                    <body name="stem1_seg7" pos="0 0 -0.017">
                      <joint name="stem1_j7x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                      <joint name="stem1_j7y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                      <geom name="stem1_g7" size="0.0012 0.0085" pos="0 0 -0.0085" type="capsule" contype="516" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                      <body name="berry1" pos="0 0 -0.017">
                        <geom name="berry1_calyx" size="0.017 0.0012" pos="0 0 -0.004" type="cylinder" contype="516" conaffinity="1047810" group="3" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 0" mass="0.0005"/>
                        <geom name="berry1_calyx_visual" size="0.006 0.002" pos="0 0 -0.002" type="cylinder" contype="0" conaffinity="0" rgba="0.25 0.55 0.2 1" mass="0"/>
                        <geom name="berry1_sepal0" size="0.008 0.003 0.0004" pos="0.0105087 0.00325072 -0.004" quat="0.958033 0.0369716 0.244626 0.144792" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry1_sepal1" size="0.008 0.003 0.0004" pos="0.000155747 0.0109989 -0.004" quat="0.689958 0.173698 0.176175 0.680257" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry1_sepal2" size="0.008 0.003 0.0004" pos="-0.0104124 0.00354697 -0.004" quat="0.158343 0.244078 0.0404315 0.955886" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry1_sepal3" size="0.008 0.003 0.0004" pos="-0.00659099 -0.00880675 -0.004" quat="-0.433754 0.221228 -0.110756 0.8664" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry1_sepal4" size="0.008 0.003 0.0004" pos="0.00633899 -0.00898984 -0.004" quat="-0.860172 0.113877 -0.219638 0.445978" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry1_fruit" size="0.013 0.013 0.017" pos="0 0 -0.019" type="ellipsoid" contype="524" conaffinity="1047810" priority="-1" friction="0.12" solref="0.012" rgba="0.8 0.08 0.1 1" mass="0.022"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="stem2_seg0" pos="-0.022 0.0599 0">
        <joint name="stem2_j0x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
        <joint name="stem2_j0y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
        <geom name="stem2_g0" size="0.0012 0.011" pos="0 0 -0.011" type="capsule" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
        <body name="stem2_seg1" pos="0 0 -0.022">
          <joint name="stem2_j1x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
          <joint name="stem2_j1y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
          <geom name="stem2_g1" size="0.0012 0.011" pos="0 0 -0.011" type="capsule" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
          <body name="stem2_seg2" pos="0 0 -0.022">
            <joint name="stem2_j2x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
            <joint name="stem2_j2y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
            <geom name="stem2_g2" size="0.0012 0.011" pos="0 0 -0.011" type="capsule" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
            <geom name="stem2_knot2" size="0.00192" pos="0 0 -0.011" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
            <body name="stem2_seg3" pos="0 0 -0.022">
              <joint name="stem2_j3x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
              <joint name="stem2_j3y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
              <geom name="stem2_g3" size="0.0012 0.011" pos="0 0 -0.011" type="capsule" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
              <body name="stem2_seg4" pos="0 0 -0.022">
                <joint name="stem2_j4x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                <joint name="stem2_j4y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                <geom name="stem2_g4" size="0.0012 0.011" pos="0 0 -0.011" type="capsule" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                <body name="stem2_seg5" pos="0 0 -0.022">
                  <joint name="stem2_j5x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                  <joint name="stem2_j5y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                  <geom name="stem2_g5" size="0.0012 0.011" pos="0 0 -0.011" type="capsule" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                  <body name="stem2_seg6" pos="0 0 -0.022">
                    <joint name="stem2_j6x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                    <joint name="stem2_j6y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                    <geom name="stem2_g6" size="0.0012 0.011" pos="0 0 -0.011" type="capsule" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                    <geom name="stem2_knot6" size="0.00192" pos="0 0 -0.011" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
                    <body name="stem2_seg7" pos="0 0 -0.022">
                      <joint name="stem2_j7x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                      <joint name="stem2_j7y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                      <geom name="stem2_g7" size="0.0012 0.011" pos="0 0 -0.011" type="capsule" contype="1028" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                      <body name="berry2" pos="0 0 -0.022">
                        <geom name="berry2_calyx" size="0.017 0.0012" pos="0 0 -0.004" type="cylinder" contype="1028" conaffinity="1047298" group="3" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 0" mass="0.0005"/>
                        <geom name="berry2_calyx_visual" size="0.006 0.002" pos="0 0 -0.002" type="cylinder" contype="0" conaffinity="0" rgba="0.25 0.55 0.2 1" mass="0"/>
                        <geom name="berry2_sepal0" size="0.008 0.003 0.0004" pos="0.00907869 0.00621107 -0.004" quat="0.925637 0.0731129 0.236354 0.286333" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry2_sepal1" size="0.008 0.003 0.0004" pos="-0.00310161 0.0105537 -0.004" quat="0.580554 0.198075 0.14824 0.775724" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry2_sepal2" size="0.008 0.003 0.0004" pos="-0.0109956 0.000311462 -0.004" quat="0.0137186 0.247379 0.00350294 0.968815" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry2_sepal3" size="0.008 0.003 0.0004" pos="-0.00369404 -0.0103612 -0.004" quat="-0.558357 0.202193 -0.142572 0.791852" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry2_sepal4" size="0.008 0.003 0.0004" pos="0.00871255 -0.00671502 -0.004" quat="-0.917159 0.0797759 -0.234189 0.312428" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry2_fruit" size="0.013 0.013 0.017" pos="0 0 -0.019" type="ellipsoid" contype="1036" conaffinity="1047298" priority="-1" friction="0.12" solref="0.012" rgba="0.8 0.08 0.1 1" mass="0.028"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="stem3_seg0" pos="0.012 -0.0201 0">
        <joint name="stem3_j0x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
        <joint name="stem3_j0y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
        <geom name="stem3_g0" size="0.0012 0.0095" pos="0 0 -0.0095" type="capsule" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
        <body name="stem3_seg1" pos="0 0 -0.019">
          <joint name="stem3_j1x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
          <joint name="stem3_j1y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
          <geom name="stem3_g1" size="0.0012 0.0095" pos="0 0 -0.0095" type="capsule" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
          <body name="stem3_seg2" pos="0 0 -0.019">
            <joint name="stem3_j2x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
            <joint name="stem3_j2y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
            <geom name="stem3_g2" size="0.0012 0.0095" pos="0 0 -0.0095" type="capsule" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
            <geom name="stem3_knot2" size="0.00192" pos="0 0 -0.0095" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
            <body name="stem3_seg3" pos="0 0 -0.019">
              <joint name="stem3_j3x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
              <joint name="stem3_j3y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
              <geom name="stem3_g3" size="0.0012 0.0095" pos="0 0 -0.0095" type="capsule" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
              <body name="stem3_seg4" pos="0 0 -0.019">
                <joint name="stem3_j4x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                <joint name="stem3_j4y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                <geom name="stem3_g4" size="0.0012 0.0095" pos="0 0 -0.0095" type="capsule" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                <body name="stem3_seg5" pos="0 0 -0.019">
                  <joint name="stem3_j5x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                  <joint name="stem3_j5y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                  <geom name="stem3_g5" size="0.0012 0.0095" pos="0 0 -0.0095" type="capsule" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                  <body name="stem3_seg6" pos="0 0 -0.019">
                    <joint name="stem3_j6x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                    <joint name="stem3_j6y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                    <geom name="stem3_g6" size="0.0012 0.0095" pos="0 0 -0.0095" type="capsule" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                    <geom name="stem3_knot6" size="0.00192" pos="0 0 -0.0095" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
                    <body name="stem3_seg7" pos="0 0 -0.019">
                      <joint name="stem3_j7x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                      <joint name="stem3_j7y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                      <geom name="stem3_g7" size="0.0012 0.0095" pos="0 0 -0.0095" type="capsule" contype="2052" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                      <body name="berry3" pos="0 0 -0.019">
                        <geom name="berry3_calyx" size="0.017 0.0012" pos="0 0 -0.004" type="cylinder" contype="2052" conaffinity="1046274" group="3" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 0" mass="0.0005"/>
                        <geom name="berry3_calyx_visual" size="0.006 0.002" pos="0 0 -0.002" type="cylinder" contype="0" conaffinity="0" rgba="0.25 0.55 0.2 1" mass="0"/>
                        <geom name="berry3_sepal0" size="0.008 0.003 0.0004" pos="0.00683771 0.0086166 -0.004" quat="0.872454 0.107612 0.222774 0.421444" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry3_sepal1" size="0.008 0.003 0.0004" pos="-0.0060819 0.00916572 -0.004" quat="0.458112 0.218003 0.116975 0.853771" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry3_sepal2" size="0.008 0.003 0.0004" pos="-0.0105965 -0.00295187 -0.004" quat="-0.131213 0.245125 -0.0335043 0.959987" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry3_sepal3" size="0.008 0.003 0.0004" pos="-0.000467115 -0.0109901 -0.004" quat="-0.67042 0.178617 -0.171186 0.69952" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry3_sepal4" size="0.008 0.003 0.0004" pos="0.0103078 -0.00384037 -0.004" quat="-0.953549 0.0438833 -0.243481 0.171861" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry3_fruit" size="0.013 0.013 0.017" pos="0 0 -0.019" type="ellipsoid" contype="2060" conaffinity="1046274" priority="-1" friction="0.12" solref="0.012" rgba="0.8 0.08 0.1 1" mass="0.024"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="stem4_seg0" pos="0.06 0.0269 0">
        <joint name="stem4_j0x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
        <joint name="stem4_j0y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
        <geom name="stem4_g0" size="0.0012 0.008" pos="0 0 -0.008" type="capsule" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
        <body name="stem4_seg1" pos="0 0 -0.016">
          <joint name="stem4_j1x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
          <joint name="stem4_j1y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
          <geom name="stem4_g1" size="0.0012 0.008" pos="0 0 -0.008" type="capsule" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
          <body name="stem4_seg2" pos="0 0 -0.016">
            <joint name="stem4_j2x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
            <joint name="stem4_j2y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
            <geom name="stem4_g2" size="0.0012 0.008" pos="0 0 -0.008" type="capsule" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
            <geom name="stem4_knot2" size="0.00192" pos="0 0 -0.008" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
            <body name="stem4_seg3" pos="0 0 -0.016">
              <joint name="stem4_j3x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
              <joint name="stem4_j3y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
              <geom name="stem4_g3" size="0.0012 0.008" pos="0 0 -0.008" type="capsule" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
              <body name="stem4_seg4" pos="0 0 -0.016">
                <joint name="stem4_j4x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                <joint name="stem4_j4y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                <geom name="stem4_g4" size="0.0012 0.008" pos="0 0 -0.008" type="capsule" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                <body name="stem4_seg5" pos="0 0 -0.016">
                  <joint name="stem4_j5x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                  <joint name="stem4_j5y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                  <geom name="stem4_g5" size="0.0012 0.008" pos="0 0 -0.008" type="capsule" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                  <body name="stem4_seg6" pos="0 0 -0.016">
                    <joint name="stem4_j6x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                    <joint name="stem4_j6y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                    <geom name="stem4_g6" size="0.0012 0.008" pos="0 0 -0.008" type="capsule" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                    <geom name="stem4_knot6" size="0.00192" pos="0 0 -0.008" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.4 0.3 0.15 1" mass="0.0001"/>
                    <body name="stem4_seg7" pos="0 0 -0.016">
                      <joint name="stem4_j7x" stiffness="0.05" armature="1e-05" damping="0.002" axis="1 0 0"/>
                      <joint name="stem4_j7y" stiffness="0.05" armature="1e-05" damping="0.002" axis="0 1 0"/>
                      <geom name="stem4_g7" size="0.0012 0.008" pos="0 0 -0.008" type="capsule" contype="4100" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 1" density="1500"/>
                      <body name="berry4" pos="0 0 -0.016">
                        <geom name="berry4_calyx" size="0.017 0.0012" pos="0 0 -0.004" type="cylinder" contype="4100" conaffinity="1044226" group="3" priority="-1" friction="0.12" solref="0.012" rgba="0.25 0.55 0.2 0" mass="0.0005"/>
                        <geom name="berry4_calyx_visual" size="0.006 0.002" pos="0 0 -0.002" type="cylinder" contype="0" conaffinity="0" rgba="0.25 0.55 0.2 1" mass="0"/>
                        <geom name="berry4_sepal0" size="0.008 0.003 0.0004" pos="0.00398594 0.0102524 -0.004" quat="0.799678 0.139695 0.204191 0.547089" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry4_sepal1" size="0.008 0.003 0.0004" pos="-0.00851892 0.00695902 -0.004" quat="0.325382 0.233036 0.0830837 0.912643" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry4_sepal2" size="0.008 0.003 0.0004" pos="-0.00925092 -0.00595152 -0.004" quat="-0.273199 0.237366 -0.0697591 0.929599" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry4_sepal3" size="0.008 0.003 0.0004" pos="0.00280154 -0.0106373 -0.004" quat="-0.767427 0.151029 -0.195956 0.591479" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry4_sepal4" size="0.008 0.003 0.0004" pos="0.0109824 -0.000622675 -0.004" quat="-0.968524 0.00700518 -0.247305 0.0274345" type="box" contype="0" conaffinity="0" rgba="0.2 0.5 0.15 1" mass="0.0001"/>
                        <geom name="berry4_fruit" size="0.013 0.013 0.017" pos="0 0 -0.019" type="ellipsoid" contype="4108" conaffinity="1044226" priority="-1" friction="0.12" solref="0.012" rgba="0.8 0.08 0.1 1" mass="0.021"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="link0">
      <inertial pos="-0.04 0 0.06" mass="0.629769" diaginertia="0.003 0.004 0.004"/>
      <geom name="link0_base" class="/" size="0.07 0.07" pos="0 0 0.07" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
      <geom name="link0_housing" class="/" size="0.062 0.025" pos="0 0 0.165" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0 -0.005 -0.07" mass="4.97068" diaginertia="0.0303626 0.0303626 0.00894723"/>
        <joint name="joint1" class="/" range="-2.8973 2.8973" armature="0.1" damping="1" limited="true"/>
        <geom name="link1_joint" class="/" size="0.062 0.06" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
        <geom name="link1_seg0" class="/" size="0.06 0.065" pos="0 0 -0.125" quat="0 1 0 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
        <geom name="link1_housing" class="/" size="0.058 0.055" quat="0.707107 0.707107 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
        <body name="link2" quat="0.707107 -0.707107 0 0" gravcomp="1">
          <inertial pos="0 -0.05 0" mass="0.646926" diaginertia="0.00273865 0.00116447 0.00273865"/>
          <joint name="joint2" class="/" range="-1.7628 1.7628" armature="0.1" damping="1" limited="true"/>
          <geom name="link2_joint" class="/" size="0.062 0.06" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
          <geom name="link2_seg0" class="/" size="0.06 0.1" pos="0 -0.1 0" quat="0.707107 -0.707107 0 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
          <geom name="link2_housing" class="/" size="0.058 0.055" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
          <body name="link3" pos="0 -0.316 0" quat="0.707107 0.707107 0 0" gravcomp="1">
            <inertial pos="0.03 0 -0.06" mass="3.2286" diaginertia="0.0154637 0.0154637 0.00488326"/>
            <joint name="joint3" class="/" range="-2.8973 2.8973" armature="0.1" damping="1" limited="true"/>
            <geom name="link3_joint" class="/" size="0.062 0.06" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
            <geom name="link3_seg0" class="/" size="0.055 0.08" pos="0 0 -0.08" quat="0 1 0 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
            <geom name="link3_seg1" class="/" size="0.055 0.04125" pos="0.04125 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
            <geom name="link3_housing" class="/" size="0.058 0.055" pos="0.0825 0 0" quat="0.707107 -0.707107 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
            <body name="link4" pos="0.0825 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
              <inertial pos="-0.05 0.05 0" mass="3.5879" diaginertia="0.014673 0.00542669 0.014673"/>
              <joint name="joint4" class="/" range="-3.0718 -0.0698" armature="0.1" damping="1" limited="true"/>
              <geom name="link4_joint" class="/" size="0.062 0.06" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
              <geom name="link4_seg0" class="/" size="0.055 0.04125" pos="-0.04125 0 0" quat="0.707107 0 0.707107 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
              <geom name="link4_seg1" class="/" size="0.055 0.06" pos="-0.0825 0.06 0" quat="0.707107 0.707107 0 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
              <geom name="link4_housing" class="/" size="0.058 0.055" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.707107 -0.707107 0 0" gravcomp="1">
                <inertial pos="0 0 -0.12" mass="1.22595" diaginertia="0.00767238 0.00767238 0.00153243"/>
                <joint name="joint5" class="/" range="-2.8973 2.8973" armature="0.1" damping="1" limited="true"/>
                <geom name="link5_joint" class="/" size="0.062 0.06" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
                <geom name="link5_seg0" class="/" size="0.05 0.105" pos="0 0 -0.155" quat="0 1 0 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
                <geom name="link5_housing" class="/" size="0.058 0.055" quat="0.707107 0.707107 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
                <body name="link6" quat="0.707107 0.707107 0 0" gravcomp="1">
                  <inertial pos="0.05 0 0" mass="1.66656" diaginertia="0.00208319 0.00304146 0.00304146"/>
                  <joint name="joint6" class="/" range="-0.0175 3.7525" armature="0.1" damping="1" limited="true"/>
                  <geom name="link6_joint" class="/" size="0.062 0.06" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
                  <geom name="link6_seg0" class="/" size="0.05 0.044" pos="0.044 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
                  <geom name="link6_housing" class="/" size="0.058 0.055" pos="0.088 0 0" quat="0.707107 -0.707107 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
                  <body name="link7" pos="0.088 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
                    <inertial pos="0 0 0.05" mass="0.735522" diaginertia="0.000985293 0.000985293 0.000744716"/>
                    <joint name="joint7" class="/" range="-2.8973 2.8973" armature="0.1" damping="1" limited="true"/>
                    <geom name="link7_joint" class="/" size="0.062 0.06" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
                    <geom name="link7_seg0" class="/" size="0.045 0.0425" pos="0 0 0.0425" quat="0 1 0 0" type="capsule" contype="16" conaffinity="32" group="2" rgba="0.95 0.95 0.95 1" mass="0"/>
                    <body name="flange" pos="0 0 0.107" gravcomp="1">
                      <geom name="flange_plate" class="/" size="0.0315 0.011" pos="0 0 -0.011" quat="0 1 0 0" type="cylinder" contype="16" conaffinity="32" group="2" rgba="0.25 0.25 0.27 1" mass="0"/>
                      <site name="flange" class="/" group="4"/>
                      <body name="finger" pos="0.02 0 0.06" quat="0 1 0 0" gravcomp="1">
                        <inertial pos="-0.015 0 0" mass="0.15" diaginertia="8e-05 8e-05 8e-05"/>
                        <geom name="finger_bracket" class="/" size="0.012 0.02 0.03" pos="-0.015 0 0.03" type="box" contype="0" conaffinity="0" group="1" rgba="0.15 0.15 0.17 1" mass="0"/>
                        <geom name="finger_housing" class="/" size="0.027 0.016" pos="-0.004 0 0" quat="0.707107 0 0.707107 0" type="cylinder" contype="2" conaffinity="4" group="1" rgba="0.15 0.15 0.17 1" mass="0"/>
                        <geom name="finger_back" class="/" quat="1 0 0 0" type="mesh" contype="2" conaffinity="4" group="1" rgba="0.15 0.15 0.17 1" mass="0" mesh="finger_back_mesh"/>
                        <geom name="membrane_skin" class="/" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.05 0.05 0.05 0.35" mass="0" mesh="membrane_mesh"/>
                        <site name="tcp" class="/" size="0.002" rgba="1 0 0 1"/>
                        <camera name="tactile_cam" class="/" quat="-0.5 -0.5 0.5 0.5" fovy="130"/>
                        <light name="tactile_led" class="/" castshadow="false" pos="0.004 0 0" dir="1 0 0" attenuation="0.2 10 0" cutoff="80" diffuse="0.9 0.9 0.85"/>
                        <body name="pin_0_0" pos="0.0137255 0.00366502 -0.0207854" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_0_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_0_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_0_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_0_1" pos="0.0137255 0.0126037 -0.0169296" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_0_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_0_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_0_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_0_2" pos="0.0137255 0.018861 -0.00947237" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_0_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_0_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_0_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_0_3" pos="0.0137255 0.021106 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_0_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_0_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_0_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_0_4" pos="0.0137255 0.018861 0.00947237" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_0_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_0_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_0_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_0_5" pos="0.0137255 0.0126037 0.0169296" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_0_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_0_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_0_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_0_6" pos="0.0137255 0.00366502 0.0207854" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_0_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_0_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_0_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_1_0" pos="0.0187255 0.00330036 -0.0187173" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_1_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_1_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_1_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_1_1" pos="0.0187255 0.0113496 -0.0152452" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_1_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_1_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_1_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_1_2" pos="0.0187255 0.0169844 -0.00852989" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_1_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_1_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_1_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_1_3" pos="0.0187255 0.019006 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_1_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_1_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_1_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_1_4" pos="0.0187255 0.0169844 0.00852989" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_1_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_1_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_1_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_1_5" pos="0.0187255 0.0113496 0.0152452" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_1_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_1_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_1_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_1_6" pos="0.0187255 0.00330036 0.0187173" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_1_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_1_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_1_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_2_0" pos="0.0237255 0.0029357 -0.0166492" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_2_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_2_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_2_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_2_1" pos="0.0237255 0.0100956 -0.0135607" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_2_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_2_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_2_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_2_2" pos="0.0237255 0.0151078 -0.00758742" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_2_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_2_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_2_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_2_3" pos="0.0237255 0.016906 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_2_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_2_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_2_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_2_4" pos="0.0237255 0.0151078 0.00758742" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_2_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_2_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_2_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_2_5" pos="0.0237255 0.0100956 0.0135607" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_2_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_2_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_2_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_2_6" pos="0.0237255 0.0029357 0.0166492" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_2_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_2_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_2_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_3_0" pos="0.0287255 0.00257104 -0.0145811" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_3_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_3_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_3_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_3_1" pos="0.0287255 0.00884155 -0.0118763" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_3_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_3_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_3_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_3_2" pos="0.0287255 0.0132312 -0.00664494" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_3_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_3_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_3_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_3_3" pos="0.0287255 0.014806 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_3_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_3_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_3_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_3_4" pos="0.0287255 0.0132312 0.00664494" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_3_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_3_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_3_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_3_5" pos="0.0287255 0.00884155 0.0118763" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_3_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_3_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_3_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_3_6" pos="0.0287255 0.00257104 0.0145811" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_3_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_3_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_3_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_4_0" pos="0.0337255 0.00220638 -0.012513" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_4_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_4_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_4_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_4_1" pos="0.0337255 0.00758752 -0.0101918" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_4_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_4_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_4_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_4_2" pos="0.0337255 0.0113545 -0.00570246" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_4_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_4_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_4_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_4_3" pos="0.0337255 0.012706 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_4_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_4_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_4_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_4_4" pos="0.0337255 0.0113545 0.00570246" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_4_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_4_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_4_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_4_5" pos="0.0337255 0.00758752 0.0101918" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_4_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_4_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_4_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_4_6" pos="0.0337255 0.00220638 0.012513" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_4_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_4_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_4_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_5_0" pos="0.0387255 0.00184172 -0.0104449" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_5_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_5_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_5_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_5_1" pos="0.0387255 0.00633349 -0.00850735" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_5_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_5_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_5_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_5_2" pos="0.0387255 0.0094779 -0.00475998" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_5_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_5_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_5_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_5_3" pos="0.0387255 0.010606 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_5_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_5_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_5_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_5_4" pos="0.0387255 0.0094779 0.00475998" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_5_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_5_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_5_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_5_5" pos="0.0387255 0.00633349 0.00850735" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_5_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_5_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_5_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_5_6" pos="0.0387255 0.00184172 0.0104449" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_5_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_5_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_5_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_6_0" pos="0.0437255 0.00147706 -0.00837681" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_6_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_6_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_6_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_6_1" pos="0.0437255 0.00507945 -0.00682289" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_6_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_6_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_6_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_6_2" pos="0.0437255 0.00760127 -0.0038175" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_6_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_6_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_6_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_6_3" pos="0.0437255 0.00850604 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_6_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_6_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_6_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_6_4" pos="0.0437255 0.00760127 0.0038175" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_6_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_6_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_6_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_6_5" pos="0.0437255 0.00507945 0.00682289" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_6_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_6_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_6_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_6_6" pos="0.0437255 0.00147706 0.00837681" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_6_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_6_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_6_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_7_0" pos="0.0487255 0.0011124 -0.00630871" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_7_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_7_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_7_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_7_1" pos="0.0487255 0.00382542 -0.00513843" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_7_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_7_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_7_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_7_2" pos="0.0487255 0.00572464 -0.00287502" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_7_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_7_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_7_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_7_3" pos="0.0487255 0.00640604 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_7_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_7_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_7_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_7_4" pos="0.0487255 0.00572464 0.00287502" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_7_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_7_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_7_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_7_5" pos="0.0487255 0.00382542 0.00513843" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_7_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_7_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_7_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_7_6" pos="0.0487255 0.0011124 0.00630871" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_7_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_7_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_7_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_8_0" pos="0.0537255 0.000747735 -0.00424062" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_8_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_8_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_8_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_8_1" pos="0.0537255 0.00257139 -0.00345397" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_8_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_8_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_8_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_8_2" pos="0.0537255 0.00384801 -0.00193255" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_8_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_8_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_8_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_8_3" pos="0.0537255 0.00430604 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_8_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_8_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_8_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_8_4" pos="0.0537255 0.00384801 0.00193255" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_8_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_8_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_8_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_8_5" pos="0.0537255 0.00257139 0.00345397" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_8_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_8_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_8_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_8_6" pos="0.0537255 0.000747735 0.00424062" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_8_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_8_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_8_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_9_0" pos="0.0587255 0.000383074 -0.00217252" quat="-0.0854389 0.976571 -0.0172139 0.196755">
                          <joint name="pin_9_0" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_9_0" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_9_0" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_9_1" pos="0.0587255 0.00131735 -0.00176951" quat="-0.308349 0.930544 -0.0621247 0.187482">
                          <joint name="pin_9_1" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_9_1" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_9_1" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_9_2" pos="0.0587255 0.00197139 -0.000990067" quat="0.514635 -0.834351 0.103686 -0.168101">
                          <joint name="pin_9_2" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_9_2" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_9_2" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_9_3" pos="0.0587255 0.00220604 0" quat="0.693178 -0.693178 0.139658 -0.139658">
                          <joint name="pin_9_3" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_9_3" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_9_3" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_9_4" pos="0.0587255 0.00197139 0.000990067" quat="0.834351 -0.514635 0.168101 -0.103686">
                          <joint name="pin_9_4" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_9_4" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_9_4" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_9_5" pos="0.0587255 0.00131735 0.00176951" quat="0.930544 -0.308349 0.187482 -0.0621247">
                          <joint name="pin_9_5" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_9_5" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_9_5" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                        <body name="pin_9_6" pos="0.0587255 0.000383074 0.00217252" quat="0.976571 -0.0854389 0.196755 -0.0172139">
                          <joint name="pin_9_6" class="/" type="slide" stiffness="60" range="-0.0005 0.006" armature="0.002" damping="0.6" axis="0 0 -1" limited="true"/>
                          <geom name="pin_9_6" class="/" size="0.002 0.005" quat="0.707107 0 0.707107 0" type="capsule" contype="2" conaffinity="4" group="2" friction="0.12" rgba="0.85 0.85 0.8 1" mass="1e-05"/>
                          <site name="marker_9_6" class="/" size="0.0008" pos="0 0 -0.002" group="3" rgba="1 1 1 1"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="actuator1" class="/" joint="joint1" ctrlrange="-2.8973 2.8973" ctrllimited="true" forcelimited="true" forcerange="-87 87" input="pos" biastype="affine" gainprm="4500" biasprm="0 -4500 -110"/>
    <general name="actuator2" class="/" joint="joint2" ctrlrange="-1.7628 1.7628" ctrllimited="true" forcelimited="true" forcerange="-87 87" input="pos" biastype="affine" gainprm="4500" biasprm="0 -4500 -160"/>
    <general name="actuator3" class="/" joint="joint3" ctrlrange="-2.8973 2.8973" ctrllimited="true" forcelimited="true" forcerange="-87 87" input="pos" biastype="affine" gainprm="3500" biasprm="0 -3500 -110"/>
    <general name="actuator4" class="/" joint="joint4" ctrlrange="-3.0718 -0.0698" ctrllimited="true" forcelimited="true" forcerange="-87 87" input="pos" biastype="affine" gainprm="3500" biasprm="0 -3500 -110"/>
    <general name="actuator5" class="/" joint="joint5" ctrlrange="-2.8973 2.8973" ctrllimited="true" forcelimited="true" forcerange="-12 12" input="pos" biastype="affine" gainprm="2000" biasprm="0 -2000 -30"/>
    <general name="actuator6" class="/" joint="joint6" ctrlrange="-0.0175 3.7525" ctrllimited="true" forcelimited="true" forcerange="-12 12" input="pos" biastype="affine" gainprm="2000" biasprm="0 -2000 -30"/>
    <general name="actuator7" class="/" joint="joint7" ctrlrange="-2.8973 2.8973" ctrllimited="true" forcelimited="true" forcerange="-12 12" input="pos" biastype="affine" gainprm="500" biasprm="0 -500 -15"/>
  </actuator>

  <custom>
    <numeric name="home_arm_qpos" size="7" data="0.224079 -0.387568 -0.204389 -2.3922 -0.0848722 2.01055 0.0706694"/>
  </custom>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0.224079 -0.387568 -0.204389 -2.3922 -0.0848722 2.01055 0.0706694 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0" ctrl="0.224079 -0.387568 -0.204389 -2.3922 -0.0848722 2.01055 0.0706694"/>
  </keyframe>
</mujoco>
